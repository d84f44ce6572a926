#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz (clang 14, ASan + UBSan, in
# build-fuzz/ or $CALIB_FUZZ_BUILD_DIR) and runs each on its seed corpus.
#
#   scripts/fuzz.sh                      every harness, 10^6 executions each
#   scripts/fuzz.sh --runs 50000 fuzz_flags
#   scripts/fuzz.sh --smoke              every harness for 10 s (the test suite)
#   scripts/fuzz.sh --keep-going ...     go on after a crash (libFuzzer -fork=1
#                                        -ignore_crashes=1)
#
# fuzz_detections_image reads each input in a forked child (CALIB_FUZZ_FORK=1,
# the harness's comment says why): a child that dies (libhdf5's own faults)
# leaves its input in <build>/child-faults/ and the run goes on;
# scripts/fuzz-triage.sh then names the library each fault is in.
# CALIB_FUZZ_FORK=0 reads in process (libhdf5's faults end the run).
#
# Seeds: tests/fuzz/corpus/<harness>/ (read only). New inputs go to
# <build>/corpus/<harness>/, crashes and hangs to <build>/findings/<harness>/,
# the log to <build>/logs/<harness>.log. Exit status 0 when no harness found
# anything, 1 otherwise (with --keep-going: always 0; read the findings).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_FUZZ_BUILD_DIR:-$root/build-fuzz}
runs=1000000
max_time=0
keep_going=0
harnesses=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --smoke) runs=0; max_time=10; shift ;;
    --max-time) max_time=$2; shift 2 ;;
    --keep-going) keep_going=1; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    fuzz_*) harnesses+=("$1"); shift ;;
    *) echo "fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[ "${#harnesses[@]}" -eq 0 ] && harnesses=(fuzz_flags fuzz_artefact fuzz_runtime fuzz_detections_image fuzz_nuscenes_json)

bash "$root/scripts/install-deps.sh" --fuzz
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
# CALIB_FUZZ_SANITIZERS=undefined builds without ASan (another folder, e.g.
# CALIB_FUZZ_BUILD_DIR=build-fuzz-ubsan): several times the executions a
# second on the HDF5 harness, whose time under ASan goes to page faults of
# libhdf5's allocations; memory errors that do not crash are then not seen.
sanitizers=${CALIB_FUZZ_SANITIZERS:-address,undefined}
case "$sanitizers" in
  address,undefined|undefined) ;;
  *) echo "fuzz.sh: CALIB_FUZZ_SANITIZERS must be address,undefined or undefined" >&2; exit 2 ;;
esac
sanitize="-fsanitize=$sanitizers -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 "${launcher[@]}" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link $sanitize" -DCMAKE_C_FLAGS="$sanitize" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=$sanitizers" \
  -DCALIB_BUILD_FUZZERS=ON -DCALIB_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j "$(nproc)" --target "${harnesses[@]}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/sanitizers/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
status=0
for h in "${harnesses[@]}"; do
  mkdir -p "$build/corpus/$h" "$build/findings/$h" "$build/logs"
  args=(-timeout=20 -rss_limit_mb=4096 -max_len=262144 -print_final_stats=1
        -artifact_prefix="$build/findings/$h/")
  [ "$runs" -gt 0 ] && args+=(-runs="$runs")
  [ "$max_time" -gt 0 ] && args+=(-max_total_time="$max_time")
  # The smoke run (the test suite) does not fail on what the in-memory HDF5
  # harness finds: with the guard off it reaches libhdf5's own faults, which
  # HDF5 1.10 has and calib survives by reading in a guarded child
  # (docs/robustness.md); its findings are listed, not fatal, there.
  keep=$keep_going
  run_env=()
  if [ "$h" = fuzz_detections_image ] && [ "${CALIB_FUZZ_FORK:-1}" != 0 ]; then
    # Reports unsymbolized: the worker dies on libhdf5's faults thousands of
    # times a run, and symbolizing each took about a second (fuzz-triage.sh
    # replays every saved input symbolized; so does a replay of a finding).
    run_env=(ASAN_OPTIONS="$ASAN_OPTIONS:symbolize=0" UBSAN_OPTIONS="$UBSAN_OPTIONS:symbolize=0")
    mkdir -p "$build/child-faults"
    export CALIB_FUZZ_FORK=1 CALIB_FUZZ_CHILD_FAULTS="$build/child-faults"
    # No RSS-watching thread in the parent (children are forked from it), and
    # room for the child's own 1 s CPU and 10 s wall limits.
    args+=(-rss_limit_mb=0 -timeout=60)
  elif [ "$h" = fuzz_detections_image ]; then
    unset CALIB_FUZZ_FORK
    [ "$max_time" -gt 0 ] && keep=1
  fi
  [ "$keep" -eq 1 ] && args+=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  start=$(date +%s)
  if env "${run_env[@]}" "$build/tests/fuzz/$h" "${args[@]}" "$build/corpus/$h" "$root/tests/fuzz/corpus/$h" \
       >"$build/logs/$h.log" 2>&1; then
    result=ok
  else
    result="FOUND SOMETHING (see $build/logs/$h.log)"
    [ "$keep" -eq 1 ] || status=1
  fi
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$build/logs/$h.log" | grep -Eo '[0-9]+$' | tail -1 || true)
  [ -z "$execs" ] && execs=$(grep -Eo '^#[0-9]+' "$build/logs/$h.log" | tail -1 | tr -d '#' || true)
  findings=$(find "$build/findings/$h" -type f | wc -l)
  extra=""
  if [ "$h" = fuzz_detections_image ] && [ -n "${CALIB_FUZZ_CHILD_FAULTS:-}" ]; then
    extra=", $(find "$CALIB_FUZZ_CHILD_FAULTS" -type f | wc -l) child fault(s) in $CALIB_FUZZ_CHILD_FAULTS (scripts/fuzz-triage.sh)"
  fi
  echo "fuzz.sh: $h: ${execs:-?} executions in $(( $(date +%s) - start )) s, $findings finding file(s): $result$extra"
done
exit "$status"
