# Differential evolution (our own), NLopt global search, Ceres local
# refinement, and the fits of the calibrators over a threshold grid.
add_library(calib_fitters
  src/ceres_refine.cpp
  src/differential_evolution.cpp
  src/direction_search.cpp
  src/fit_classification.cpp
  src/fit_common.cpp
  src/fit_cost.cpp
  src/fit_regression.cpp
  src/fit_result.cpp
  src/nlopt_search.cpp
  src/schedule.cpp
  src/sobol.cpp)
add_library(calib::fitters ALIAS calib_fitters)
target_include_directories(calib_fitters PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calib_fitters PUBLIC calib::objectives
                      PRIVATE NLopt::nlopt_cxx Ceres::ceres TBB::tbb)
