#!/usr/bin/env bash
# What the frame bootstrap costs (issue 29, item 4's target: at most 3x):
# `calib evaluate --json` without and with `--bootstrap 1000`, run in turn
# (run 1 of each, then run 2 of each, ...: a drift of the machine's speed
# falls on both alike), on the default validation split (`calib synth`,
# 6000 frames, 247 k detections) and on 2.5 M detections (`calib synth
# --samples 60000`), --part all, the paper's 12 thresholds. Prints the
# median wall and CPU time (user + system) of each and the ratio of the
# medians; then the Python peer (benchmarks/bootstrap_peer.py: the same
# resampling in numpy, weighted bincounts over the frames' rows) on the
# same file, its per-resample time and calib's beside it.
# Usage: benchmarks/bootstrap_cost.sh [RUNS] [WORKDIR]
#   SIZES="small large" picks the files, REPLICATES (1000) the resamples,
#   PEER_REPLICATES (20) the peer's; CALIB_BIN the binary.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
runs=${1:-5}
# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"
work_dir "${2:-}"
replicates=${REPLICATES:-1000}
peer_replicates=${PEER_REPLICATES:-20}
sizes=${SIZES:-small large}
declare -A frames=([small]=6000 [large]=60000)

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs: $runs; binary: $calib"
for size in $sizes; do
  file=$work/$size/val.h5
  [ -f "$file" ] || "$calib" synth --samples "${frames[$size]}" --no-shift --out "$work/$size" >/dev/null
  : >"$work/plain.$size" && : >"$work/boot.$size"
  for _ in $(seq "$runs"); do
    for kind in plain boot; do
      extra=()
      [ "$kind" = boot ] && extra=(--bootstrap "$replicates")
      start=$(date +%s%N)
      /usr/bin/time -f '%U %S' -o "$work/cpu" "$calib" evaluate --data "$file" --part all \
        --json "$work/$kind.json" --no-curves "${extra[@]}" >/dev/null
      end=$(date +%s%N)
      echo "$(( (end - start) / 1000000 )) $(awk '{ print ($1 + $2) * 1000 }' "$work/cpu")" >>"$work/$kind.$size"
    done
  done
  n=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['detections/logit'].size)" "$file")
  awk -v size="$size" -v n="$n" -v reps="$replicates" '
    function median(a, k,   i, j, t) {
      for (i = 1; i <= k; ++i) for (j = i + 1; j <= k; ++j) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
      return (k % 2) ? a[(k + 1) / 2] : (a[k / 2] + a[k / 2 + 1]) / 2
    }
    FNR == 1 { file++ }
    file == 1 { pw[FNR] = $1; pc[FNR] = $2; k = FNR }
    file == 2 { bw[FNR] = $1; bc[FNR] = $2 }
    END {
      mpw = median(pw, k); mpc = median(pc, k); mbw = median(bw, k); mbc = median(bc, k)
      printf "%s (%d detections): evaluate %d ms wall, %d ms CPU; --bootstrap %d %d ms wall, %d ms CPU;", size, n, mpw, mpc, reps, mbw, mbc
      printf " ratio %.2f wall, %.2f CPU; %.3f ms CPU a resample\n", mbw / mpw, mbc / mpc, (mbc - mpc) / reps
    }' "$work/plain.$size" "$work/boot.$size"
  /usr/bin/python3 "$root/benchmarks/bootstrap_peer.py" "$file" --replicates "$peer_replicates"
done
