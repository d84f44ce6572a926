find_package(ZLIB REQUIRED)  # bench_io.cpp makes its zlib streams
add_executable(calib_benchmarks bench_metrics.cpp bench_fits.cpp bench_io.cpp bench_runtime.cpp)
target_link_libraries(calib_benchmarks PRIVATE calib::fitters calib::core calib::io calib::runtime benchmark::benchmark
                      TBB::tbb hdf5::hdf5 ZLIB::ZLIB)
target_include_directories(calib_benchmarks SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
set_target_properties(calib_benchmarks PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The float tanh's error bound that the MCA objective's float32 pass assumes,
# checked over every float once per instruction set (not run by the tests:
# about 40 s each; see the source).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  find_package(xsimd 8 REQUIRED)
  foreach(isa sse2 avx2 avx512)
    add_executable(calib_float_tanh_error_${isa} float_tanh_error.cpp)
    target_include_directories(calib_float_tanh_error_${isa} SYSTEM PRIVATE ${xsimd_INCLUDE_DIRS})
    target_include_directories(calib_float_tanh_error_${isa} PRIVATE ${PROJECT_SOURCE_DIR}/kernels/src)
    set_target_properties(calib_float_tanh_error_${isa} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  endforeach()
  target_compile_options(calib_float_tanh_error_avx2 PRIVATE ${CALIB_AVX2_FLAGS})
  target_compile_options(calib_float_tanh_error_avx512 PRIVATE ${CALIB_AVX512_FLAGS}
                         -Wno-maybe-uninitialized -Wno-uninitialized)
  target_compile_definitions(calib_float_tanh_error_avx512 PRIVATE CALIB_TANH_CHECK_AVX512)
endif()

# The nuScenes JSON read in MB/s, calib's reader against nlohmann-json
# (benchmarks/detection_compare.sh runs it).
add_executable(calib_bench_json bench_json_read.cpp)
target_link_libraries(calib_bench_json PRIVATE calib::io calib::core nlohmann_json::nlohmann_json)
set_target_properties(calib_bench_json PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
