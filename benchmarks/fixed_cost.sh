#!/usr/bin/env bash
# Fixed cost and memory of one calib process (issue 11, item 5): median wall
# time of N runs and peak RSS (GNU time's "Maximum resident set size": the
# largest of calib and its guarded reader child) of `calib validate`, a
# closed-form HB fit at one threshold (of the part calib), and `calib
# evaluate` without and with an artefact on a 98,991-detection file, the default validation split (247 k
# detections) and a 2.5 M-detection file (`calib synth --samples 2400, 6000,
# 60000`), next to the size of the arrays each command reads (as stored).
# Needs a built tree and python3-h5py. SIZES="s98 small large" picks files.
# Wall times on a shared machine vary with its load; the CPU time (user +
# system of calib and its child) varies less.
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

# One line per run: wall s, CPU s (user + system, calib and its child), peak RSS KiB.
measure() {
  for _ in $(seq "$runs"); do
    /usr/bin/time -f '%e %U %S %M' "$@" 2>&1 >/dev/null | tail -1
  done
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

# s98: 2,400 frames, 98,991 detections (the size of the default split's
# calibration part); small: the default split; large: 2.5 M detections.
sizes=${SIZES:-s98 small large}
declare -A frames=([s98]=2400 [small]=6000 [large]=60000)
for size in $sizes; do
  [ -f "$work/$size/val.h5" ] || "$calib" synth --samples "${frames[$size]}" --no-shift --out "$work/$size" >/dev/null
done

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs per job: $runs; binary: $calib"
printf '%-38s %8s %8s %8s %9s %7s %9s\n' job "wall s" "CPU s" "peak MB" "arrays MB" ratio "limit MB"
# Medians of wall and CPU time, the largest peak RSS, the arrays read,
# peak / arrays, and issue 11's limit 1.5 x arrays + 50 MB.
row() {
  local label=$1 arrays=$2; shift 2
  measure "$@" | awk -v label="$label" -v arrays="$arrays" '
    { wall[NR] = $1; cpu[NR] = $2 + $3; if ($4 > rss) rss = $4 }
    function median(a, n,   i, j, t) {
      for (i = 1; i <= n; ++i) for (j = i + 1; j <= n; ++j) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
      return (n % 2) ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
    }
    END { printf "%-38s %8.3f %8.3f %8.0f %9s %7.2f %9.0f\n", label, median(wall, NR), median(cpu, NR), rss / 1024, arrays, rss / 1024 / arrays, 1.5 * arrays + 50 }'
}
eval_sets="sample label logit matched center_dist mean var gt score_calibrated var_calibrated"
for size in $sizes; do
  file=$work/$size/val.h5
  n=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['detections/logit'].size)" "$file")
  all=$(arrays_mb "$file")
  row "validate ($size, $n dets)" "$all" "$calib" validate "$file"
  row "fit cls HB global t=0.3 (part calib)" "$(arrays_mb "$file" sample label logit matched center_dist)" \
    "$calib" fit --data "$file" --task cls --method HB --scope global --thresholds 0.3 --out "$work/hb.json" --quiet
  # shellcheck disable=SC2086
  for part in calib all; do
    [ "$size" != small ] && [ "$part" = calib ] && continue
    row "evaluate --part $part ($size)" "$(arrays_mb "$file" $eval_sets)" \
      "$calib" evaluate --data "$file" --part "$part" --json "$work/eval-$size-$part.json"
  done
  # With an artefact: a classification TS (Ceres, 12 thresholds) and a
  # regression TS (one threshold) fitted on the file's calibration part, and
  # evaluated on the whole file. Neither map reads the ego distance or the
  # density, so the arrays read are those of an evaluation without one.
  [ -f "$work/$size/cls-ts.json" ] || "$calib" fit --data "$file" --task cls --method TS --scope global \
    --fitter ceres --out "$work/$size/cls-ts.json" --quiet
  [ -f "$work/$size/reg-ts.json" ] || "$calib" fit --data "$file" --task reg --method TS --scope global \
    --thresholds 0.3 --out "$work/$size/reg-ts.json" --quiet
  for kind in cls reg; do
    row "evaluate --artefact $kind-TS --part all" "$(arrays_mb "$file" $eval_sets)" \
      "$calib" evaluate --data "$file" --artefact "$work/$size/$kind-ts.json" --part all \
      --json "$work/eval-$size-$kind-ts.json"
  done
done
