# calib report's steps, a library of their own so that tests link them.
add_library(calib_report STATIC
  report/scan.cpp
  report/rank.cpp
  report/tables.cpp
  report/svg.cpp
  report/plots.cpp
  report/plots_data.cpp
  report/write.cpp)
target_include_directories(calib_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_report PUBLIC calib::io)
add_library(calib::report ALIAS calib_report)

add_executable(calib
  main.cpp
  commands/apply.cpp
  commands/evaluate.cpp
  commands/export.cpp
  commands/fit.cpp
  commands/report.cpp
  commands/sweep.cpp
  commands/synth.cpp
  commands/table.cpp
  commands/validate.cpp)
target_include_directories(calib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib PRIVATE calib_report calib::io calib::fitters CLI11::CLI11 TBB::tbb)
set_target_properties(calib PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
