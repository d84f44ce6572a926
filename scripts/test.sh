#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite (Catch2 through ctest); then
# the same tests built with AddressSanitizer + UBSan in a second folder
# ($CALIB_BUILD_DIR-asan, leaks reported); then a libFuzzer smoke run of
# every harness (10 s each; scripts/fuzz.sh). docs/robustness.md says what
# each step covers and costs. CALIB_SANITIZERS=OFF or CALIB_FUZZ_SMOKE=OFF
# skips a step (for a quick local run; CI runs all three).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/build.sh"
(cd "$build" && ctest --output-on-failure -j "$(nproc)")

if [ "${CALIB_SANITIZERS:-ON}" != OFF ]; then
  asan="$build-asan"
  sanitize="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
  # -O1 -g and no NDEBUG: usable stacks, assertions on, tests fast enough.
  CALIB_BUILD_DIR="$asan" CALIB_BUILD_TARGETS="calib calib_tests calib_deploy_tests" \
    bash "$root/scripts/build.sh" \
    -DCMAKE_CXX_FLAGS="$sanitize" -DCMAKE_C_FLAGS="$sanitize" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g" -DCMAKE_C_FLAGS_RELEASE="-O1 -g" \
    -DCALIB_BUILD_BENCHMARKS=OFF
  # Not under the sanitizers: the consumer test installs and builds the
  # example package (a build check, not a memory check, run above).
  ASAN_OPTIONS=detect_leaks=1:detect_stack_use_after_return=1:check_initialization_order=1 \
  LSAN_OPTIONS="suppressions=$root/tests/sanitizers/lsan.supp:print_suppressions=0" \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir "$asan" --output-on-failure -j "$(nproc)" -E "example consumer"
fi

if [ "${CALIB_FUZZ_SMOKE:-ON}" != OFF ]; then
  CALIB_FUZZ_BUILD_DIR="$build-fuzz" bash "$root/scripts/fuzz.sh" --smoke
fi
