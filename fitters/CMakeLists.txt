# Differential evolution (our own), NLopt global search, Ceres local
# refinement, and the fits of the calibrators over a threshold grid.
add_library(calib_fitters
  src/box_newton.cpp
  src/ceres_module_loader.cpp
  src/ceres_refine.cpp
  src/differential_evolution.cpp
  src/direction_search.cpp
  src/fit_classification.cpp
  src/fit_common.cpp
  src/fit_cost.cpp
  src/fit_regression.cpp
  src/fit_request.cpp
  src/fit_result.cpp
  src/fit_settings.cpp
  src/mca_scale_search.cpp
  src/mca_search.cpp
  src/multi_start.cpp
  src/nlopt_search.cpp
  src/schedule.cpp
  src/setting_text.cpp
  src/sobol.cpp)
add_library(calib::fitters ALIAS calib_fitters)
target_include_directories(calib_fitters PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(calib_fitters PUBLIC calib::objectives
                      PRIVATE NLopt::nlopt_cxx TBB::tbb ${CMAKE_DL_LIBS})

# Ceres (with glog, SuiteSparse, LAPACK) lives in a module of its own,
# libcalib_ceres.so, loaded at the first Ceres refinement
# (src/ceres_module.hpp): loading them took 9 ms of every calib process's
# start, fitted with Ceres or not. In the build tree it sits in <build>/lib,
# and calib_fitters knows that path; installed, in <prefix>/lib/calib (and
# beside the Python extension).
add_library(calib_ceres_module MODULE ceres_module/ceres_module.cpp)
target_link_libraries(calib_ceres_module PRIVATE Ceres::ceres)
set_target_properties(calib_ceres_module PROPERTIES
  OUTPUT_NAME calib_ceres
  PREFIX lib
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
add_dependencies(calib_fitters calib_ceres_module)
set_source_files_properties(src/ceres_module_loader.cpp PROPERTIES
  COMPILE_DEFINITIONS "CALIB_CERES_MODULE_BUILD_PATH=\"$<TARGET_FILE:calib_ceres_module>\"")
install(TARGETS calib_ceres_module LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/calib)
