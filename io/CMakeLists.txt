add_library(calib_io
  src/artefact_json.cpp
  src/atomic_file.cpp
  src/detections_file.cpp
  src/evaluation_json.cpp
  src/sha256.cpp)
add_library(calib::io ALIAS calib_io)
target_include_directories(calib_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calib_io PUBLIC calib::core nlohmann_json::nlohmann_json
                      PRIVATE hdf5::hdf5_cpp hdf5::hdf5)
