# Loss functions over a data slice for the calibrators' fits.
add_library(calib_objectives
  src/confidence_objectives.cpp
  src/isotonic_feature_objective.cpp
  src/objective.cpp
  src/variance_objectives.cpp)
add_library(calib::objectives ALIAS calib_objectives)
target_include_directories(calib_objectives PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calib_objectives PUBLIC calib::core)
