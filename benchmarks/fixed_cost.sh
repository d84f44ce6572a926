#!/usr/bin/env bash
# Fixed cost and memory of one calib process (issue 11, item 5): median wall
# time of N runs and peak RSS (GNU time's "Maximum resident set size": the
# largest of calib and its guarded reader child) of `calib validate`, a
# closed-form HB fit at one threshold (part calib: 98,991 detections of the
# default split), and `calib evaluate` on the default validation split
# (247 k detections, part calib and all) and on a 2.5 M-detection file
# (`calib synth --samples 60000`), next to the size of the arrays each
# command reads (as stored). Needs a built tree and python3-h5py.
# Usage: benchmarks/fixed_cost.sh [RUNS] [WORKDIR]   (CALIB_BIN picks the binary)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
runs=${1:-5}
work=${2:-}
if [ -z "$work" ]; then
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$work"

# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"

peak_mb() {
  /usr/bin/time -v "$@" 2>&1 >/dev/null | awk '/Maximum resident set size/ {printf "%.0f", $6 / 1024}'
}

# Bytes of the named /detections datasets as stored (their element size x count).
arrays_mb() {
  local file=$1; shift
  /usr/bin/python3 - "$file" "$@" <<'PY'
import sys, h5py
f = h5py.File(sys.argv[1], "r")["detections"]
names = sys.argv[2:] or list(f.keys())
print(f"{sum(f[n].size * f[n].dtype.itemsize for n in names if n in f) / 2**20:.0f}")
PY
}

[ -f "$work/small/val.h5" ] || "$calib" synth --out "$work/small" >/dev/null
[ -f "$work/large/val.h5" ] || "$calib" synth --samples 60000 --no-shift --out "$work/large" >/dev/null

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs per job: $runs; binary: $calib"
printf '%-34s %10s %9s %10s %8s\n' job "median s" "peak MB" "arrays MB" "ratio"
row() {
  local label=$1 arrays=$2; shift 2
  local t m
  t=$(median "$@")
  m=$(peak_mb "$@")
  printf '%-34s %10.3f %9s %10s %8.2f\n' "$label" "$t" "$m" "$arrays" "$(echo "$m / $arrays" | bc -l)"
}
eval_sets="sample label logit matched center_dist mean var gt score_calibrated var_calibrated"
for size in small large; do
  file=$work/$size/val.h5
  n=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['detections/logit'].size)" "$file")
  all=$(arrays_mb "$file")
  row "validate ($size, $n dets)" "$all" "$calib" validate "$file"
  row "fit cls HB global t=0.3 (part calib)" "$(arrays_mb "$file" sample label logit matched center_dist)" \
    "$calib" fit --data "$file" --task cls --method HB --scope global --thresholds 0.3 --out "$work/hb.json" --quiet
  # shellcheck disable=SC2086
  for part in calib all; do
    [ "$size" = large ] && [ "$part" = calib ] && continue
    row "evaluate --part $part ($size)" "$(arrays_mb "$file" $eval_sets)" \
      "$calib" evaluate --data "$file" --part "$part" --json "$work/eval-$size-$part.json"
  done
done
