configure_file(src/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
add_library(calib_core
  src/artefact.cpp
  src/bootstrap.cpp
  src/bootstrap_cost.cpp
  src/bootstrap_intervals.cpp
  src/bootstrap_statistics.cpp
  src/calibrators.cpp
  src/density.cpp
  src/detection_bootstrap.cpp
  src/detection_metrics.cpp
  src/detections.cpp
  src/golden_vectors.cpp
  src/grid.cpp
  src/matching.cpp
  src/math.cpp
  src/metrics.cpp
  src/resamples.cpp
  src/nuscenes_benchmark.cpp
  src/raw_boxes.cpp
  src/evaluate.cpp
  src/evaluate_artefact.cpp
  src/evaluate_bootstrap.cpp
  src/evaluate_detection.cpp
  src/evaluate_detection_bootstrap.cpp
  src/rng.cpp
  src/simulate.cpp
  src/simulate_raw.cpp
  src/simulate_queries.cpp
  src/split.cpp
  src/z_source.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_library(calib::core ALIAS calib_core)
target_include_directories(calib_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(calib_core PROPERTIES EXPORT_NAME core)
# Its public headers use C++20 (std::span); consumers get the standard with the target.
target_compile_features(calib_core PUBLIC cxx_std_20)
target_link_libraries(calib_core PUBLIC calib::definitions Eigen3::Eigen PRIVATE calib::kernels Boost::boost TBB::tbb)
