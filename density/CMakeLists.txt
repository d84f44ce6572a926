# The query-density estimators of DESIGN section 13 (gda, gmm, flow): fit
# per class, score, normalise. Depends on libcalib only (its Rng and Error);
# knows nothing of HDF5, JSON, the CLI or Python (io/ reads and writes the
# model file).
add_library(calib_density
  src/estimators.cpp
  src/features.cpp
  src/flow_estimator.cpp
  src/flow_training.cpp
  src/gaussian_density.cpp
  src/gaussian_mixture.cpp
  src/gda.cpp
  src/gda_estimator.cpp
  src/gmm_estimator.cpp
  src/kmeans.cpp
  src/model.cpp
  src/quadratic_forms.cpp
  src/real_nvp.cpp
  src/settings.cpp)
add_library(calib::density ALIAS calib_density)
target_include_directories(calib_density PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(calib_density PUBLIC calib::core Eigen3::Eigen PRIVATE calib::kernels TBB::tbb)
