add_executable(calib_benchmarks bench_metrics.cpp bench_fits.cpp bench_runtime.cpp)
target_link_libraries(calib_benchmarks PRIVATE calib::fitters calib::core calib::io calib::runtime benchmark::benchmark
                      TBB::tbb)
set_target_properties(calib_benchmarks PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
