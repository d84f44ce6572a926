# What `cmake --install` puts under the prefix:
#   lib/libcalib_core.a            libcalib (calib::core), and lib/libcalib_kernels.a, its
#                                  SIMD passes (calib::kernels)
#   lib/calib/libcalib_ceres.so    the Ceres module the fitters load at their first Ceres
#                                  refinement (fitters/CMakeLists.txt)
#   include/calib/*.hpp            its headers, the definitions (calib::definitions) and the
#                                  header-only runtime (calib::runtime)
#   bin/calib                      the command-line program (calib::calib), so a consumer's
#                                  build can run `calib export` itself
#   lib/cmake/calib/               calibConfig.cmake and its version file
#   lib/python3.X/site-packages/calib/  the Python package (CALIB_BUILD_PYTHON; its rules are in
#                                  python/CMakeLists.txt, CALIB_PYTHON_INSTALL_DIR moves it)
include(CMakePackageConfigHelpers)

install(TARGETS calib_definitions calib_kernels calib_core calib_runtime calib
  EXPORT calibTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/definitions/include/calib
                  ${PROJECT_SOURCE_DIR}/libcalib/include/calib
                  ${PROJECT_SOURCE_DIR}/runtime/include/calib
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

set(CALIB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/calib)
install(EXPORT calibTargets NAMESPACE calib:: DESTINATION ${CALIB_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/calibConfig.cmake.in
  ${PROJECT_BINARY_DIR}/calibConfig.cmake
  INSTALL_DESTINATION ${CALIB_CMAKE_DIR})
# 0.x releases may change the API between minor versions.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/calibConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/calibConfig.cmake ${PROJECT_BINARY_DIR}/calibConfigVersion.cmake
  DESTINATION ${CALIB_CMAKE_DIR})
