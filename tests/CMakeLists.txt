include(Catch)
add_subdirectory(deploy)
option(CALIB_BUILD_FUZZERS "Build the libFuzzer harnesses of tests/fuzz (clang; scripts/fuzz.sh)" OFF)
if(CALIB_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

find_package(ZLIB REQUIRED)  # test_deflate_filter.cpp makes its zlib streams
add_executable(calib_tests
  support.cpp
  test_artefact.cpp
  test_beta.cpp
  test_bootstrap.cpp
  test_bootstrap_cost.cpp
  test_bootstrap_coverage.cpp
  test_bootstrap_golden.cpp
  test_calibrators.cpp
  test_dair_angle.cpp
  test_cli.cpp
  test_cli_density.cpp
  test_cli_fit.cpp
  test_cli_flags.cpp
  test_fit_settings.cpp
  test_coverage.cpp
  test_de.cpp
  test_density_files.cpp
  test_density_flow.cpp
  test_density_gaussian.cpp
  test_density_gmm.cpp
  test_density_model.cpp
  test_deflate_filter.cpp
  test_shuffle_filter.cpp
  test_detection_bootstrap.cpp
  test_detection_golden.cpp
  test_detection_io.cpp
  test_match_bad_input.cpp
  test_match_index.cpp
  test_raw_hash_beside.cpp
  nuscenes_fixture.cpp
  test_detections_file.cpp
  test_detections_source.cpp
  test_cli_source.cpp
  test_sweep_raw.cpp
  test_evaluate.cpp
  test_export_apply.cpp
  test_fit_auto.cpp
  test_fit_classification.cpp
  test_fit_regression.cpp
  test_kernels.cpp
  test_golden_evaluate.cpp
  test_golden_metrics.cpp
  test_hostile_artefacts.cpp
  test_grid_split.cpp
  test_guarded_child.cpp
  test_hostile_files.cpp
  test_metrics_hand.cpp
  test_onnx_wire.cpp
  test_outputs.cpp
  test_report.cpp
  test_report_intervals.cpp
  test_report_refit.cpp
  test_rng.cpp
  test_schedule.cpp
  test_sha256.cpp
  test_simulate.cpp
  test_sweep.cpp
  test_sweep_bootstrap.cpp
  test_sweep_refit.cpp
  test_synth_queries.cpp
  test_sweep_density_ablation.cpp
  test_density_histogram.cpp
  test_z_source.cpp)
target_include_directories(calib_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(calib_tests PRIVATE ${CALIB_TEST_COMPILE_OPTIONS_LIST})
target_link_libraries(calib_tests PRIVATE calib::density calib::kernels calib::report calib::io calib::fitters calib::core calib::cli_options calib::runtime Catch2::Catch2WithMain
                      hdf5::hdf5_cpp hdf5::hdf5 ZLIB::ZLIB nlohmann_json::nlohmann_json)
target_compile_definitions(calib_tests PRIVATE
  CALIB_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden/data"
  CALIB_HOSTILE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/hostile"
  CALIB_BINARY="$<TARGET_FILE:calib>"
  CALIB_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  CALIB_DEPLOY_DIR="${CALIB_DEPLOY_DIR}")
add_dependencies(calib_tests calib calib_deploy_fixtures)
catch_discover_tests(calib_tests)
# The slowest tests' costs, so that a parallel ctest starts them first (read
# after the discovered tests are added; scripts/test-costs.sh writes it).
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/test_costs.cmake)

# The report rendered in headless Chromium (Debian chromium, installed by
# scripts/install-deps.sh --test): DOM, marks, screenshot not blank.
add_test(NAME report_browser
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser/test_report_browser.sh $<TARGET_FILE:calib>
                 ${CMAKE_CURRENT_BINARY_DIR}/tmp/report_browser)
set_tests_properties(report_browser PROPERTIES TIMEOUT 600 COST 15)

# ONNX exports (calib export --format onnx) checked with Debian's python3-onnx
# and run in onnxruntime (npm's onnxruntime-node, pinned by
# tests/onnx/package-lock.json, installed into the build tree on the first
# run); skipped, saying why, where those cannot be had.
add_test(NAME onnx_export
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/onnx/run_tests.sh $<TARGET_FILE:calib> ${CALIB_DEPLOY_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/tmp/onnx)
set_tests_properties(onnx_export PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 COST 20)

# A sweep's shards under real engines equal the single-process sweep
# (tests/cluster): a one-node SLURM cluster (Debian slurm-wlm and munge, as
# root) running `sbatch --array`, and GNU parallel; each skipped, saying why,
# where its engine is not installed.
foreach(engine slurm parallel)
  add_test(NAME cluster_${engine}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_cluster.sh ${engine} $<TARGET_FILE:calib>
                   ${CMAKE_CURRENT_BINARY_DIR}/tmp/cluster_${engine})
  set_tests_properties(cluster_${engine} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 COST 13)
endforeach()
