# The deployment runtime: header-only C++17, standard library and nlohmann-json only.
add_library(calib_runtime INTERFACE)
add_library(calib::runtime ALIAS calib_runtime)
target_include_directories(calib_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(calib_runtime INTERFACE cxx_std_17)
target_link_libraries(calib_runtime INTERFACE calib::definitions nlohmann_json::nlohmann_json)
set_target_properties(calib_runtime PROPERTIES EXPORT_NAME runtime)
