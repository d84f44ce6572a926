#!/usr/bin/env bash
# Matching and detection quality, calib against the nuScenes devkit's Python
# on the same boxes, side by side in one run (docs/benchmarks.md, "Matching
# and detection quality").
#
#   benchmarks/detection_compare.sh [SAMPLES] [RUNS] [DEVKIT]
#
# SAMPLES frames of `calib synth --raw --raw-json` (default 40000: about
# 1.1 M predictions and 1.3 M ground-truth boxes), RUNS runs of each side
# taken in turn (default 3), DEVKIT the nuscenes-devkit repository (default
# the fetched mirror; tests/golden/nuscenes/README.md). Prints the medians:
#   calib  `calib match --pred raw/val.h5` then `calib evaluate` on its
#          output (both whole processes; evaluate measures calibration and
#          detection quality), wall and CPU; `calib evaluate --data
#          raw/val.h5` alone (one process, matched on the fly); and the
#          issue's comparison, match plus detection metrics as one process:
#          `calib evaluate --data raw/val.h5 --detection-only`;
#   devkit benchmarks/devkit_detection.py: its accumulate + calc_ap +
#          calc_tp over every class and distance (DetectionEval.evaluate),
#          and its whole process (json load, EvalBoxes, filters, metrics);
# the ratios; whether mAP and NDS agree to 1e-9; the JSON read in MB/s
# (calib_bench_json: simdjson against nlohmann-json); and each calib
# process's peak RSS against "its arrays + 50 MB" (the uncompressed bytes
# of the input datasets it reads, from h5py).
# Needs build/bin/calib and build/bin/calib_bench_json (scripts/build.sh
# --all) and Debian's /usr/bin/python3 with numpy and h5py.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
samples=${1:-40000}
runs=${2:-3}
devkit=${3:-/work/.mirror/nutonomy+nuscenes-devkit/repo}
calib=${CALIB_BINARY:-$root/build/bin/calib}
bench_json=${CALIB_BENCH_JSON:-$root/build/bin/calib_bench_json}
py=/usr/bin/python3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "detection_compare: $samples samples, $runs runs each, $(nproc) cores, $(date -u +%FT%TZ)"
"$calib" synth --out "$work" --samples "$samples" --no-shift --raw --raw-json >/dev/null
raw=$work/raw
"$py" -c "
import h5py, sys
f = h5py.File('$raw/val.h5')
print('input: %d predictions, %d ground-truth boxes, %d samples' % (
    f['predictions/label'].shape[0], f['ground_truth/label'].shape[0], f['samples/token'].shape[0]))"

# One run of calib: both processes, wall and CPU (user + system) each.
calib_run() {
  local out=$work/m.h5
  /usr/bin/time -f '%e %U %S %M' -o "$work/t_match" "$calib" match --pred "$raw/val.h5" --out "$out" >/dev/null
  /usr/bin/time -f '%e %U %S %M' -o "$work/t_eval" "$calib" evaluate --data "$out" --json "$work/e.json" >/dev/null
  awk 'FNR == 1 { wall += $1; cpu += $2 + $3 } END { printf "%.3f %.3f\n", wall, cpu }' \
    "$work/t_match" "$work/t_eval" >> "$work/calib_times"
  awk '{ print $4 }' "$work/t_match" >> "$work/rss_match"
  awk '{ print $4 }' "$work/t_eval" >> "$work/rss_eval"
  # One process: evaluate on the raw predictions (matched on the fly).
  /usr/bin/time -f '%e %U %S %M' -o "$work/t_one" "$calib" evaluate --data "$raw/val.h5" --json "$work/e1.json" >/dev/null
  awk '{ printf "%.3f %.3f %d\n", $1, $2 + $3, $4 }' "$work/t_one" >> "$work/one_times"
  # Match plus detection metrics, the devkit's work, as one process.
  /usr/bin/time -f '%e %U %S %M' -o "$work/t_det" "$calib" evaluate --data "$raw/val.h5" --detection-only \
    --json "$work/d1.json" >/dev/null
  awk '{ printf "%.3f %.3f %d\n", $1, $2 + $3, $4 }' "$work/t_det" >> "$work/det_times"
}
devkit_run() {
  local t0 t1
  t0=$(date +%s.%N)
  "$py" "$root/benchmarks/devkit_detection.py" "$raw/val.results.json" "$raw/val.gt.json" "$devkit" > "$work/devkit.json"
  t1=$(date +%s.%N)
  "$py" -c "import json; d = json.load(open('$work/devkit.json')); print('%.3f %.3f %.3f' % (d['metrics'], d['total'], $t1 - $t0))" \
    >> "$work/devkit_times"
}
for _ in $(seq "$runs"); do
  calib_run
  devkit_run
done

median_of() {  # column $2 of file $1
  awk -v c="$2" '{ print $c }' "$1" | sort -g | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'
}
calib_wall=$(median_of "$work/calib_times" 1)
calib_cpu=$(median_of "$work/calib_times" 2)
devkit_metrics=$(median_of "$work/devkit_times" 1)
devkit_process=$(median_of "$work/devkit_times" 3)
printf 'calib match + evaluate (two processes): median wall %8.2f s, CPU %8.2f s\n' "$calib_wall" "$calib_cpu"
printf 'calib evaluate on raw (one process):     median wall %8.2f s, CPU %8.2f s, peak RSS %.0f MiB\n' \
  "$(median_of "$work/one_times" 1)" "$(median_of "$work/one_times" 2)" "$(( $(median_of "$work/one_times" 3) / 1024 ))"
printf 'calib evaluate --detection-only on raw:  median wall %8.2f s, CPU %8.2f s, peak RSS %.0f MiB\n' \
  "$(median_of "$work/det_times" 1)" "$(median_of "$work/det_times" 2)" "$(( $(median_of "$work/det_times" 3) / 1024 ))"
echo "  its runs (wall CPU RSS-KiB): $(tr '\n' ';' < "$work/det_times")"
printf 'devkit accumulate + calc_ap + calc_tp:  median      %8.2f s\n' "$devkit_metrics"
echo "  its runs (metrics total process): $(tr '\n' ';' < "$work/devkit_times")"
printf 'devkit whole process (load, filter, metrics): median %8.2f s\n' "$devkit_process"
awk -v c="$calib_wall" -v m="$devkit_metrics" -v p="$devkit_process" 'BEGIN {
  printf "ratio devkit metrics / calib wall: %.1fx; devkit process / calib wall: %.1fx\n", m / c, p / c }'
awk -v c="$(median_of "$work/one_times" 1)" -v m="$devkit_metrics" -v p="$devkit_process" 'BEGIN {
  printf "ratio devkit metrics / calib one-process wall: %.1fx; devkit process / it: %.1fx\n", m / c, p / c }'
# The devkit is single-threaded Python (its wall time is its CPU time); on a
# shared machine calib's CPU time is the steadier figure.
awk -v c="$(median_of "$work/one_times" 2)" -v m="$devkit_metrics" 'BEGIN {
  printf "ratio devkit metrics / calib one-process CPU: %.1fx\n", m / c }'
# The issue's figure: the devkit's metrics against calib's match plus
# detection metrics as one whole process.
awk -v w="$(median_of "$work/det_times" 1)" -v c="$(median_of "$work/det_times" 2)" -v m="$devkit_metrics" 'BEGIN {
  printf "ratio devkit metrics / calib --detection-only: %.1fx by wall, %.1fx by CPU\n", m / w, m / c }'

# The same figures: calib's evaluate --json against the devkit's summary.
"$py" -c "
import json
c = json.load(open('$work/e.json'))['detection']; d = json.load(open('$work/devkit.json'))
one = json.load(open('$work/e1.json'))['detection']
only = json.load(open('$work/d1.json'))['detection']
print('calib evaluate on raw: detection member %s that of match + evaluate' % ('equal to' if one == c else 'DIFFERENT from'))
print('calib evaluate --detection-only: detection member %s that of match + evaluate' % ('equal to' if only == c else 'DIFFERENT from'))
ok = abs(c['mean_ap'] - d['mean_ap']) <= 1e-9 and abs(c['nd_score'] - d['nd_score']) <= 1e-9
print('figures: calib mAP %.10f NDS %.10f, devkit mAP %.10f NDS %.10f: %s' % (
    c['mean_ap'], c['nd_score'], d['mean_ap'], d['nd_score'], 'equal to 1e-9' if ok else 'DIFFERENT'))"

# Peak RSS against the arrays each process holds + 50 MB.
"$py" -c "
import h5py
def nbytes(path, groups):
    f = h5py.File(path)
    return sum(f[g][k].size * f[g][k].dtype.itemsize for g in groups if g in f for k in f[g]
               if isinstance(f[g][k], h5py.Dataset) and f[g][k].dtype.kind != 'O')
m = nbytes('$raw/val.h5', ['predictions', 'ground_truth']) / 2**20
e = nbytes('$work/m.h5', ['detections', 'ground_truth']) / 2**20
rss_m = max(int(l) for l in open('$work/rss_match')) / 1024
rss_e = max(int(l) for l in open('$work/rss_eval')) / 1024
print('peak RSS: match %.0f MiB against arrays %.0f MiB + 50 = %.0f (%.2fx); evaluate %.0f MiB against %.0f + 50 = %.0f (%.2fx)' % (
    rss_m, m, m + 50, rss_m / (m + 50), rss_e, e, e + 50, rss_e / (e + 50)))"

# The JSON read: simdjson against nlohmann on the same two files.
"$bench_json" "$raw/val.results.json" "$raw/val.gt.json" "$runs"
/usr/bin/time -f '%e %M' -o "$work/t_json" "$calib" match --pred "$raw/val.results.json" --gt "$raw/val.gt.json" \
  --out "$work/mj.h5" >/dev/null
awk '{ printf "calib match from the JSON forms: %.2f s wall, peak RSS %.0f MiB\n", $1, $2 / 1024 }' "$work/t_json"
