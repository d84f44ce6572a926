find_package(ZLIB REQUIRED)  # bench_io.cpp makes its zlib streams
add_executable(calib_benchmarks bench_metrics.cpp bench_bootstrap.cpp bench_fits.cpp bench_io.cpp bench_runtime.cpp)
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

# The C++ runtime's throughput on raw input files, beside onnxruntime on the
# ONNX export (benchmarks/onnx_compare.sh).
add_executable(calib_runtime_throughput runtime_throughput.cpp)
target_link_libraries(calib_runtime_throughput PRIVATE calib::runtime)
set_target_properties(calib_runtime_throughput PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The density model file's format measured (docs/choices.md): HDF5 against JSON.
add_executable(calib_density_model_format density_model_format.cpp)
target_link_libraries(calib_density_model_format PRIVATE calib::io calib::density nlohmann_json::nlohmann_json)
set_target_properties(calib_density_model_format PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The flow's engine measured (docs/choices.md, "The flow's engine"): calib's
# Eigen RealNVP against the same network in libtorch's C++ API. Built only
# where Debian's libtorch-dev is installed; calib itself does not use it.
find_package(Torch QUIET)
if(Torch_FOUND)
  add_executable(calib_density_flow_engines density_flow_engines.cpp)
  target_link_libraries(calib_density_flow_engines PRIVATE calib::density TBB::tbb ${TORCH_LIBRARIES})
  # libtorch's headers are not warning-clean under -Wpedantic.
  target_compile_options(calib_density_flow_engines PRIVATE -w)
  set_target_properties(calib_density_flow_engines PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
else()
  message(STATUS "calib_density_flow_engines not built: libtorch-dev (find_package(Torch)) not found")
endif()
# The nuScenes JSON read in MB/s, calib's reader against nlohmann-json
# (benchmarks/detection_compare.sh runs it).
add_executable(calib_bench_json bench_json_read.cpp)
target_link_libraries(calib_bench_json PRIVATE calib::io calib::core nlohmann_json::nlohmann_json)
set_target_properties(calib_bench_json PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
