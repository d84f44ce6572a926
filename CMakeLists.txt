cmake_minimum_required(VERSION 3.25)
project(calib VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CALIB_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(CALIB_BUILD_TESTS "Build the Catch2 test suite" ON)
option(CALIB_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# Options for the test programs' own sources only, after the build type's
# flags. By default -O1: the test sources (Catch2 2's header in each) compile
# in 59 % of -O3's CPU time, and the tests' run time is in the libraries they
# call, which keep the build type's flags. The sanitizer build of
# scripts/test.sh gives -O0 (2.4x faster than -O1 under ASan).
set(CALIB_TEST_COMPILE_OPTIONS "-O1" CACHE STRING "Extra compile options for the test programs' sources")
separate_arguments(CALIB_TEST_COMPILE_OPTIONS_LIST UNIX_COMMAND "${CALIB_TEST_COMPILE_OPTIONS}")

add_compile_options(-Wall -Wextra -Wpedantic)
# No fused multiply-add contraction: the same bits whatever -march says, and
# the arithmetic that the runtime and exported headers reproduce exactly.
add_compile_options(-ffp-contract=off)
# GCC 12 reports -Wrestrict inside libstdc++ for ordinary std::string
# concatenation at -O2 (GCC bug 105651, a false positive fixed in GCC 13).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
if(CALIB_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(NLopt 2.7 CONFIG REQUIRED
             HINTS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx)
find_package(Ceres 2.1 REQUIRED)
find_package(HDF5 1.10 REQUIRED COMPONENTS C CXX)
find_package(nlohmann_json 3.11 REQUIRED)
# simdjson's On-Demand API reads nuScenes results JSON (hundreds of MB) at parse speed.
find_package(simdjson 3.0 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(TBB REQUIRED)
# libcrypto's SHA-256 (run-time dispatch to SHA-NI/AVX2) hashes inputs at disk speed.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)

# The Python package (DESIGN section 10): AUTO (the default) builds it where
# Python 3 (interpreter and headers), numpy and pybind11 are found, decided
# anew at every configure, so that installing them later (the test command
# does) turns it on; ON insists, OFF skips it. The extension links the static
# libraries, so they are always compiled position-independent (one build
# serves the program and the extension; no rebuild when Python appears).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(python/FindPythonDeps.cmake)
set(CALIB_BUILD_PYTHON AUTO CACHE STRING "Build the Python package calib: AUTO, ON or OFF")
set_property(CACHE CALIB_BUILD_PYTHON PROPERTY STRINGS AUTO ON OFF)
if(CALIB_BUILD_PYTHON STREQUAL "AUTO")
  set(calib_python ${CALIB_PYTHON_DEPS_FOUND})
elseif(CALIB_BUILD_PYTHON)
  if(NOT CALIB_PYTHON_DEPS_FOUND)
    message(FATAL_ERROR "CALIB_BUILD_PYTHON=ON but ${CALIB_PYTHON_DEPS_MISSING}; install them "
                        "(scripts/install-deps.sh --test) or configure with -DCALIB_BUILD_PYTHON=OFF")
  endif()
  set(calib_python ON)
else()
  set(calib_python OFF)
endif()

# The instruction sets the SIMD kernels are compiled for besides the x86-64
# baseline (kernels/, chosen at run time), and the programs that check a
# kernel's arithmetic per instruction set (benchmarks/float_tanh_error.cpp).
set(CALIB_AVX2_FLAGS -mavx2 -mfma)
set(CALIB_AVX512_FLAGS -mavx512f -mavx512cd -mavx512dq -mavx512bw -mavx512vl -mavx2 -mfma)

# The core: data model, metrics, calibrators. Knows nothing of HDF5, JSON or the CLI.
# The one definition of every calibrator, the artefact model and parser.
add_subdirectory(definitions)
add_subdirectory(kernels)
add_subdirectory(libcalib)
add_subdirectory(density)
add_subdirectory(runtime)
add_subdirectory(objectives)
add_subdirectory(fitters)
add_subdirectory(io)
add_subdirectory(apps)
# cmake --install: libcalib, the runtime headers, the calib program and the
# package config behind find_package(calib).
include(cmake/install.cmake)

if(CALIB_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2.13 REQUIRED)
  add_subdirectory(tests)
endif()
# After enable_testing(), so that its pytest suite is registered with ctest.
if(calib_python)
  add_subdirectory(python)
elseif(CALIB_BUILD_TESTS)
  # ctest reports the suite as skipped (exit 77), with the reason.
  add_test(NAME python_tests COMMAND sh -c "echo 'python_tests skipped: the Python package was not built (CALIB_BUILD_PYTHON=${CALIB_BUILD_PYTHON}; ${CALIB_PYTHON_DEPS_MISSING})'; exit 77")
  set_tests_properties(python_tests PROPERTIES SKIP_RETURN_CODE 77)
endif()
if(CALIB_BUILD_BENCHMARKS)
  find_package(benchmark 1.7 REQUIRED)
  add_subdirectory(benchmarks)
endif()
