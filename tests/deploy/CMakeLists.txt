# Deployment tests: the runtime and the exports, built as C++17 (the
# standard they promise) against fixtures that generate.cmake fits and
# exports with the calib program at build time.
set(CALIB_DEPLOY_DIR ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
set(CALIB_DEPLOY_DIR ${CALIB_DEPLOY_DIR} PARENT_SCOPE)
add_custom_command(
  OUTPUT ${CALIB_DEPLOY_DIR}/cases.inc
  COMMAND ${CMAKE_COMMAND} -DCALIB=$<TARGET_FILE:calib> -DOUT=${CALIB_DEPLOY_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/generate.cmake
  DEPENDS calib ${CMAKE_CURRENT_SOURCE_DIR}/generate.cmake
  COMMENT "Fitting and exporting the deployment test artefacts")
add_custom_target(calib_deploy_fixtures DEPENDS ${CALIB_DEPLOY_DIR}/cases.inc)

add_executable(calib_deploy_tests test_runtime.cpp test_exports.cpp test_runtime_alloc.cpp)
set_target_properties(calib_deploy_tests PROPERTIES CXX_STANDARD 17 CXX_EXTENSIONS OFF)
target_compile_options(calib_deploy_tests PRIVATE ${CALIB_TEST_COMPILE_OPTIONS_LIST})
target_include_directories(calib_deploy_tests PRIVATE ${CALIB_DEPLOY_DIR} ${CALIB_DEPLOY_DIR}/include)
target_link_libraries(calib_deploy_tests PRIVATE calib::runtime Catch2::Catch2WithMain)
target_compile_definitions(calib_deploy_tests PRIVATE
  CALIB_DEPLOY_DIR="${CALIB_DEPLOY_DIR}"
  CALIB_DEPLOY_TMP="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(calib_deploy_tests calib_deploy_fixtures)
catch_discover_tests(calib_deploy_tests TEST_PREFIX "deploy: ")

# The example consumer, built from an install prefix (needs everything built).
add_test(NAME "deploy: the example consumer builds against the installed package and runs"
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer -DARTEFACT=${CALIB_DEPLOY_DIR}/cls_da_ts_classwise.json
          -DCXX=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.cmake)
set_tests_properties("deploy: the example consumer builds against the installed package and runs"
  PROPERTIES TIMEOUT 600)
