#!/usr/bin/env bash
# The test command. Sets up (installing the test-only packages), builds
# everything and runs the whole test suite through ctest (Catch2, the deploy
# tests, pytest, the report in headless Chromium); then the tests again built
# with AddressSanitizer + UBSan in a second folder ($CALIB_BUILD_DIR-asan,
# leaks reported); then a libFuzzer smoke run of every harness
# (scripts/fuzz.sh). docs/robustness.md says what each step covers and costs.
# CALIB_SANITIZERS=OFF or CALIB_FUZZ_SMOKE=OFF skips a step (for a quick local
# run; CI runs all three).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
bash "$root/scripts/build.sh" --all
(cd "$build" && ctest --output-on-failure -j "$(nproc)")

if [ "${CALIB_SANITIZERS:-ON}" != OFF ]; then
  asan="$build-asan"
  sanitize="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
  # -O1 and no NDEBUG: assertions on, the libraries fast enough; -g1: stacks
  # with file and line, and a third less compile time than -g. The test
  # programs' own sources at -O0 (CALIB_TEST_COMPILE_OPTIONS): they compile
  # 2.4x faster and their run time is in the libraries they call. Programs
  # linked -no-pie: a position-independent calib under ASan makes 1.5 M
  # relative relocations at every start (250 ms of CPU, against 140 ms), and
  # the tests start calib and calib_tests thousands of times.
  CALIB_BUILD_DIR="$asan" CALIB_BUILD_TARGETS="calib calib_tests calib_deploy_tests" \
    bash "$root/scripts/build.sh" --all \
    -DCMAKE_CXX_FLAGS="$sanitize" -DCMAKE_C_FLAGS="$sanitize" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined -no-pie" \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1" -DCMAKE_C_FLAGS_RELEASE="-O1 -g1" \
    -DCALIB_TEST_COMPILE_OPTIONS=-O0 \
    -DCALIB_BUILD_BENCHMARKS=OFF -DCALIB_BUILD_PYTHON=OFF
  # Left out under the sanitizers (docs/robustness.md): the consumer test
  # (installs and builds the example package: a build check, run above), the
  # Python suite (not built here), the browser test (Chromium, not ours), the
  # onnxruntime and cluster tests (onnxruntime, SLURM and parallel are not
  # ours; calib's part of them, export, apply and sweep, runs in other
  # sanitized tests, and the ONNX reader's in calib_tests [onnx]), and
  # eight long fitting tests and three long end-to-end ones (14 min of the 2
  # cores under ASan, run above in the Release build) whose code other tests
  # under the sanitizers run too (docs/robustness.md).
  slow="class-wise calibration lowers the test D-ECE|every NLopt global algorithm reaches the optimum"
  slow="$slow|Beta: every route lands on scipy's fit|class-wise variance calibration lowers the test MCA_xyz"
  slow="$slow|TS recovers a known variance scale|Depth recovers an affine variance-distance law"
  slow="$slow|known maps are recovered within their statistical error|DE keeps the same trials when the objective"
  slow="$slow|gda's cells equal a plain sweep on gda-scored splits|end to end: features -> gda density"
  slow="$slow|ties across frames and rows: copies of runs of equal scores"
  ASAN_OPTIONS=detect_leaks=1:detect_stack_use_after_return=1:check_initialization_order=1 \
  LSAN_OPTIONS="suppressions=$root/tests/sanitizers/lsan.supp:print_suppressions=0" \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir "$asan" --output-on-failure -j "$(nproc)" -E "example consumer|python|browser|onnx_export|cluster_|$slow"
fi

if [ "${CALIB_FUZZ_SMOKE:-ON}" != OFF ]; then
  CALIB_FUZZ_BUILD_DIR="$build-fuzz" bash "$root/scripts/fuzz.sh" --smoke
fi
