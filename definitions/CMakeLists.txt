# The definitions every layer shares: each calibrator's map and traits
# (maps.hpp, scalar.hpp: C++17, standard library only), the artefact data
# model and its one parser (artefact_reader.hpp: with nlohmann-json), and the
# error type. Header-only; libcalib, io, the runtime and the exporter use it.
add_library(calib_definitions INTERFACE)
add_library(calib::definitions ALIAS calib_definitions)
target_include_directories(calib_definitions INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(calib_definitions INTERFACE cxx_std_17)
target_link_libraries(calib_definitions INTERFACE nlohmann_json::nlohmann_json)
set_target_properties(calib_definitions PROPERTIES EXPORT_NAME definitions)
