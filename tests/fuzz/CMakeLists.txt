# libFuzzer harnesses (clang only). scripts/fuzz.sh configures a separate
# build folder with CALIB_BUILD_FUZZERS=ON and clang, where every library is
# compiled with -fsanitize=fuzzer-no-link,address,undefined (coverage
# feedback and sanitizers) and each harness is linked with -fsanitize=fuzzer.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CALIB_BUILD_FUZZERS needs clang (libFuzzer); use scripts/fuzz.sh")
endif()

function(calib_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

calib_fuzzer(fuzz_detections_image calib::io calib::core)
calib_fuzzer(fuzz_artefact calib::io calib::core nlohmann_json::nlohmann_json)
calib_fuzzer(fuzz_runtime calib::runtime)
calib_fuzzer(fuzz_flags calib::cli_options)
calib_fuzzer(fuzz_nuscenes_json calib::io calib::core)
add_custom_target(calib_fuzzers DEPENDS fuzz_detections_image fuzz_artefact fuzz_runtime fuzz_flags fuzz_nuscenes_json)
