add_executable(calib
  main.cpp
  commands/apply.cpp
  commands/evaluate.cpp
  commands/export.cpp
  commands/fit.cpp
  commands/methods.cpp
  commands/report.cpp
  commands/report_plots.cpp
  commands/sweep.cpp
  commands/synth.cpp
  commands/table.cpp
  commands/validate.cpp)
target_include_directories(calib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib PRIVATE calib::io calib::fitters CLI11::CLI11 TBB::tbb)
set_target_properties(calib PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
