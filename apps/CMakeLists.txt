# Flag text to typed options: the CLI's parsers, also linked by tests and
# fuzz harnesses (include "options/flag_text.hpp").
add_library(calib_cli_options STATIC
  options/fit_options.cpp
  options/flag_text.cpp)
target_include_directories(calib_cli_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_cli_options PUBLIC calib::fitters CLI11::CLI11)
add_library(calib::cli_options ALIAS calib_cli_options)
# calib report's steps, a library of their own so that tests link them.
add_library(calib_report STATIC
  report/scan.cpp
  report/rank.cpp
  report/intervals.cpp
  report/refit.cpp
  report/tables.cpp
  report/svg.cpp
  report/plots.cpp
  report/plots_data.cpp
  report/split_data.cpp
  report/write.cpp
  report/estimator_table.cpp
  report/density_histogram.cpp
  commands/sweep_fingerprint.cpp)
target_include_directories(calib_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_report PUBLIC calib::io calib::cli_options)
add_library(calib::report ALIAS calib_report)

add_executable(calib
  main.cpp
  commands/apply.cpp
  commands/bootstrap_flags.cpp
  commands/bootstrap_table.cpp
  commands/density.cpp
  commands/density_scoring.cpp
  commands/detection_table.cpp
  commands/evaluate.cpp
  commands/export.cpp
  commands/fit.cpp
  commands/match.cpp
  commands/match_density.cpp
  commands/methods.cpp
  commands/report.cpp
  commands/source_flags.cpp
  commands/sweep.cpp
  commands/sweep_bootstrap.cpp
  commands/sweep_density_ablation.cpp
  commands/sweep_detection.cpp
  commands/sweep_inputs.cpp
  commands/sweep_outputs.cpp
  commands/sweep_plan.cpp
  commands/sweep_progress.cpp
  commands/sweep_refit.cpp
  commands/sweep_run.cpp
  commands/synth.cpp
  commands/synth_queries.cpp
  commands/table.cpp
  commands/validate.cpp)
target_include_directories(calib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib PRIVATE calib_report calib::cli_options calib::io calib::fitters CLI11::CLI11 TBB::tbb)
set_target_properties(calib PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin
                      CALIB_STATIC_HDF5 ${CALIB_STATIC_HDF5})
