# The definitions that exported headers copy (the one text of every map).
set(CALIB_DEFINITIONS_DIR ${PROJECT_SOURCE_DIR}/definitions/include/calib/definitions)
file(READ ${CALIB_DEFINITIONS_DIR}/scalar.hpp CALIB_SCALAR_DEFINITIONS)
file(READ ${CALIB_DEFINITIONS_DIR}/maps.hpp CALIB_MAP_DEFINITIONS)
configure_file(src/definitions_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/definitions_text.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CALIB_DEFINITIONS_DIR}/scalar.hpp ${CALIB_DEFINITIONS_DIR}/maps.hpp)

add_library(calib_io
  ${CMAKE_CURRENT_BINARY_DIR}/definitions_text.cpp
  src/artefact_json.cpp
  src/atomic_file.cpp
  src/detections_file.cpp
  src/detections_wire.cpp
  src/evaluation_json.cpp
  src/export_header.cpp
  src/export_json.cpp
  src/guarded_child.cpp
  src/sha256.cpp)
add_library(calib::io ALIAS calib_io)
target_include_directories(calib_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(calib_io PUBLIC calib::core nlohmann_json::nlohmann_json
                      PRIVATE hdf5::hdf5_cpp hdf5::hdf5 OpenSSL::Crypto)
