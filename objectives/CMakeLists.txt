# Loss functions over a data slice for the calibrators' fits. Their per-row
# passes are the SIMD kernels (kernels/), chosen at run time by the CPU.
add_library(calib_objectives
  src/confidence_objectives.cpp
  src/isotonic_feature_objective.cpp
  src/objective.cpp
  src/variance_objectives.cpp)
add_library(calib::objectives ALIAS calib_objectives)
target_include_directories(calib_objectives PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(calib_objectives PUBLIC calib::core calib::kernels PRIVATE TBB::tbb)
