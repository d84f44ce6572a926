#!/usr/bin/env bash
# Replays each input a forked child of fuzz_detections_image died on
# (<build>/child-faults/, scripts/fuzz.sh) in process, under ASan, and names
# the library of the first frame outside the sanitizer runtime: a fault in
# libhdf5 is libhdf5's own (the CLI's guarded read ends it in exit 3, checked
# by tests/test_hostile_files.cpp for every file of tests/hostile/hdf5/); a
# fault in calib's code is a finding. Prints one line per input and a count
# per library; exit status 1 when any fault is in calib's code.
#
# A worker that died on a fault signal or its CPU limit names, in the file
# name, whose code it was in (child-...-sig11-libhdf5, ...-calib, ...-unknown:
# see FaultSite in tests/fuzz/fuzz_detections_image.cpp). Inputs it called
# libhdf5's are counted without a replay (about a second each) unless
# --replay-all; every other input is replayed.
#
#   scripts/fuzz-triage.sh [--replay-all] [FAULTS_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_FUZZ_BUILD_DIR:-$root/build-fuzz}
replay_all=0
if [ "${1:-}" = --replay-all ]; then replay_all=1; shift; fi
faults=${1:-$build/child-faults}
harness="$build/tests/fuzz/fuzz_detections_image"
[ -x "$harness" ] || { echo "fuzz-triage: build the harness first (scripts/fuzz.sh --runs 1 fuzz_detections_image)" >&2; exit 2; }
export ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1:symbolize=1
export UBSAN_OPTIONS=print_stacktrace=1
declare -A count
status=0
# libFuzzer writes a replayed crash as crash-<sha1> into the prefix: not here.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
shopt -s nullglob
for f in "$faults"/*; do
  if [ "$replay_all" -eq 0 ] && [[ "$f" == *-libhdf5 ]]; then
    where="libhdf5 (the worker's own verdict, not replayed)"
    count[$where]=$(( ${count[$where]:-0} + 1 ))
    continue
  fi
  # A huge allocation is reported by the malloc limit, with the stack that
  # asked for it (libFuzzer's RSS limit, checked by a thread, prints none).
  out=$(env -u CALIB_FUZZ_FORK -u CALIB_FUZZ_CHILD_FAULTS timeout 60 "$harness" -timeout=5 -rss_limit_mb=0 -malloc_limit_mb=2048 -artifact_prefix="$scratch/" "$f" 2>&1 || true)
  # The first stack of the report: a fault is libhdf5's when a libhdf5 frame
  # comes before any frame of calib's own code (a hang reports the stack the
  # timeout interrupted, which runs through libhdf5 the same way).
  stack=$(printf '%s\n' "$out" | awk '/^ +#[0-9]+ /{print; seen=1; next} seen{exit}')
  first_hdf5=$(printf '%s\n' "$stack" | grep -n 'libhdf5' | head -1 | cut -d: -f1 || true)
  first_calib=$(printf '%s\n' "$stack" | grep -n ' calib::' | head -1 | cut -d: -f1 || true)
  frame=$(printf '%s\n' "$stack" | grep -E 'libhdf5| calib::' | head -1 | sed 's/^ *//' | cut -c1-160 || true)
  if [ -n "$first_hdf5" ] && { [ -z "$first_calib" ] || [ "$first_hdf5" -lt "$first_calib" ]; }; then
    where=libhdf5
  elif printf '%s' "$out" | grep -q 'ERROR: \|deadly signal\|runtime error'; then
    where=calib
    status=1
  elif printf '%s' "$out" | grep -q 'Executed .* in'; then
    where="none (no fault in process: the child's fault did not recur)"
  else
    where=unknown
    status=1
  fi
  [ "$where" = libhdf5 ] || [ "${where:0:4}" = none ] || echo "$(basename "$f"): $where: $frame"
  count[$where]=$(( ${count[$where]:-0} + 1 ))
done
for k in "${!count[@]}"; do echo "fuzz-triage: ${count[$k]} input(s): $k"; done
exit "$status"
