# The definitions that exported headers copy (the one text of every map).
set(CALIB_DEFINITIONS_DIR ${PROJECT_SOURCE_DIR}/definitions/include/calib/definitions)
file(READ ${CALIB_DEFINITIONS_DIR}/scalar.hpp CALIB_SCALAR_DEFINITIONS)
file(READ ${CALIB_DEFINITIONS_DIR}/maps.hpp CALIB_MAP_DEFINITIONS)
configure_file(src/definitions_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/definitions_text.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CALIB_DEFINITIONS_DIR}/scalar.hpp ${CALIB_DEFINITIONS_DIR}/maps.hpp)

add_library(calib_io
  ${CMAKE_CURRENT_BINARY_DIR}/definitions_text.cpp
  src/array_bundle.cpp
  src/artefact_json.cpp
  src/atomic_file.cpp
  src/bootstrap_json.cpp
  src/deflate_filter.cpp
  src/shuffle_filter.cpp
  src/density_model_file.cpp
  src/detection_json.cpp
  src/detections_file.cpp
  src/detections_source.cpp
  src/detections_wire.cpp
  src/evaluation_json.cpp
  src/export_header.cpp
  src/export_json.cpp
  src/export_onnx.cpp
  src/export_onnx_append.cpp
  src/features_file.cpp
  src/guarded_child.cpp
  src/guarded_h5_reader.cpp
  src/hdf5_writer.cpp
  src/match_cache.cpp
  src/nuscenes_json.cpp
  src/onnx_calibrator.cpp
  src/onnx_graph.cpp
  src/onnx_model_reader.cpp
  src/onnx_table.cpp
  src/predictions_file.cpp
  src/predictions_writer.cpp
  src/protobuf_wire.cpp
  src/query_writer.cpp
  src/raw_input.cpp
  src/sha256.cpp
  src/background_sha256.cpp
  src/sha256_ni.cpp)
add_library(calib::io ALIAS calib_io)
target_include_directories(calib_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# libhdf5, shared or static by the target that links calib_io: a target
# with the property CALIB_STATIC_HDF5 set (the calib program, when
# CALIB_STATIC_HDF5 is ON) gets Debian's static archives. The shared
# libhdf5 brings about 30 more shared libraries (libcurl with its TLS and
# Kerberos stack, for a virtual file driver calib never uses), whose loading
# and relocation were 13 ms of the 36 ms a `calib --help` takes
# (docs/benchmarks.md, "Fixed cost and memory"). Tests, fuzz harnesses and
# the Python module (a shared object: the archives are not built for one)
# link the shared library.
option(CALIB_STATIC_HDF5 "link the calib program with libhdf5's static archives" ON)
set(CALIB_HDF5_STATIC_LIBS "")
find_package(ZLIB REQUIRED)
if(CALIB_STATIC_HDF5)
  list(GET HDF5_C_LIBRARIES 0 CALIB_HDF5_SHARED_C)
  get_filename_component(CALIB_HDF5_LIBDIR "${CALIB_HDF5_SHARED_C}" DIRECTORY)
  find_library(CALIB_HDF5_STATIC_C NAMES libhdf5.a libhdf5_serial.a PATHS ${CALIB_HDF5_LIBDIR} NO_DEFAULT_PATH)
  find_library(CALIB_HDF5_STATIC_CXX NAMES libhdf5_cpp.a libhdf5_serial_cpp.a PATHS ${CALIB_HDF5_LIBDIR}
               NO_DEFAULT_PATH)
  find_library(CALIB_SZ_LIBRARY NAMES sz)
  if(CALIB_HDF5_STATIC_C AND CALIB_HDF5_STATIC_CXX AND CALIB_SZ_LIBRARY AND ZLIB_FOUND)
    # The archives' own dependencies (libhdf5.settings, "Extra libraries");
    # libcurl only if an object that needs it is pulled in.
    set(CALIB_HDF5_STATIC_LIBS ${CALIB_HDF5_STATIC_CXX} ${CALIB_HDF5_STATIC_C} ${CALIB_SZ_LIBRARY}
        ZLIB::ZLIB ${CMAKE_DL_LIBS} m "-Wl$<COMMA>--push-state$<COMMA>--as-needed" curl
        "-Wl$<COMMA>--pop-state")
    message(STATUS "calib program: static libhdf5 (${CALIB_HDF5_STATIC_C})")
  else()
    message(STATUS "calib program: shared libhdf5 (no static archive found; CALIB_STATIC_HDF5 has no effect)")
  endif()
endif()
set(CALIB_HDF5_LINK "$<$<BOOL:$<TARGET_PROPERTY:CALIB_STATIC_HDF5>>:${CALIB_HDF5_STATIC_LIBS}>"
    "$<$<NOT:$<BOOL:$<TARGET_PROPERTY:CALIB_STATIC_HDF5>>>:hdf5::hdf5_cpp;hdf5::hdf5>")
if(NOT CALIB_HDF5_STATIC_LIBS)
  set(CALIB_HDF5_LINK hdf5::hdf5_cpp hdf5::hdf5)
endif()
target_include_directories(calib_io SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(calib_io PRIVATE ${HDF5_DEFINITIONS})
# libdeflate inflates the deflate filter's chunks (src/deflate_filter.cpp),
# registered by libhdf5's exported but internal H5Z_register: where it does
# not link, libhdf5's own zlib filter stays (docs/choices.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
include(CheckCSourceCompiles)
set(CMAKE_REQUIRED_INCLUDES ${HDF5_INCLUDE_DIRS})
set(CMAKE_REQUIRED_DEFINITIONS ${HDF5_DEFINITIONS})
set(CMAKE_REQUIRED_LIBRARIES ${HDF5_C_LIBRARIES})
check_c_source_compiles([[
#include <hdf5.h>
herr_t H5Z_register(const H5Z_class2_t* cls);
int main(void) { return H5Z_register(0) == 0 && H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0; }
]] CALIB_HAVE_H5Z_REGISTER)
unset(CMAKE_REQUIRED_INCLUDES)
unset(CMAKE_REQUIRED_DEFINITIONS)
unset(CMAKE_REQUIRED_LIBRARIES)
set_property(SOURCE src/deflate_filter.cpp src/shuffle_filter.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             "CALIB_HAVE_H5Z_REGISTER=$<BOOL:${CALIB_HAVE_H5Z_REGISTER}>")
target_link_libraries(calib_io PUBLIC calib::core calib::density nlohmann_json::nlohmann_json
                      PRIVATE simdjson::simdjson ${CALIB_HDF5_LINK} PkgConfig::LIBDEFLATE ZLIB::ZLIB ${CMAKE_DL_LIBS}
                      Threads::Threads)
# libcrypto is loaded at the first hash (src/sha256.cpp), by the file name
# its development symlink points to (libcrypto.so.3 for OpenSSL 3): only its
# headers are used at build time.
file(REAL_PATH "${OPENSSL_CRYPTO_LIBRARY}" calib_crypto_real)
get_filename_component(calib_crypto_file "${calib_crypto_real}" NAME)
string(REGEX REPLACE "^(libcrypto\\.so\\.[0-9]+).*$" "\\1" calib_crypto_soname "${calib_crypto_file}")
set(CALIB_LIBCRYPTO_SONAME "${calib_crypto_soname}" CACHE STRING
    "The file name calib loads OpenSSL's libcrypto by (for SHA-256)")
target_include_directories(calib_io SYSTEM PRIVATE ${OPENSSL_INCLUDE_DIR})
set_source_files_properties(src/sha256.cpp PROPERTIES
  COMPILE_DEFINITIONS "CALIB_LIBCRYPTO_SONAME=\"${CALIB_LIBCRYPTO_SONAME}\"")
