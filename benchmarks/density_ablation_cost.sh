#!/usr/bin/env bash
# What calib sweep --density-estimators (issue 28 item 5, the estimator
# ablation) adds to a sweep: the same sweep without and with the ablation,
# run in turn (run 1 of each, then run 2 of each: a drift of the machine's
# speed falls on both alike), each into a fresh --out folder so that nothing
# is kept. Prints the median wall and CPU time (user + system) and peak RSS
# of each, the ratio of the medians, and the disk the ablation's folder
# (models, scored copies of every split, sub-sweeps) takes. There is no
# Python peer: the ablation is calib's own pipeline (density fit, density
# score, sweep), each step of which docs/density.md and docs/benchmarks.md
# compare with its peer.
# Usage: benchmarks/density_ablation_cost.sh [RUNS] [WORKDIR]
#   VAL, SHIFT_DIR, TRAIN: the validation split, the folder of shifted splits
#   and the training features (default: calib synth --query-features into
#   WORKDIR/data; for the main job's inputs: VAL=data/matched/val.h5
#   SHIFT_DIR=data/matched/shift TRAIN=data/features/train.h5);
#   SWEEP_ARGS the sweep's flags (default: the end-to-end table's methods with
#   the main job's --bootstrap 200), ABLATION_ARGS the ablation's; CALIB_BIN
#   the binary.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
runs=${1:-3}
# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"
work_dir "${2:-}"
if [ -z "${VAL:-}" ]; then
  [ -f "$work/data/val.h5" ] || "$calib" synth --out "$work/data" --query-features >/dev/null
  VAL=$work/data/val.h5 SHIFT_DIR=$work/data/shift TRAIN=$work/data/features/train.h5
fi
read -r -a sweep_args <<<"${SWEEP_ARGS:---methods cls:PS,cls:DA-PS,cls:IR,cls:DA-IR --bootstrap 200}"
read -r -a ablation_args <<<"${ABLATION_ARGS:---density-estimators gda,gmm,flow --gmm-components 3 --flow-epochs 5}"

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs: $runs; binary: $calib"
: >"$work/plain.times" && : >"$work/ablation.times"
for run in $(seq "$runs"); do
  for kind in plain ablation; do
    flags=()
    [ "$kind" = ablation ] && flags=("${ablation_args[@]}" --train-features "$TRAIN")
    out=$work/out-$kind-$run
    rm -rf "$out"
    start=$(date +%s%N)
    /usr/bin/time -f '%U %S %M' -o "$work/cpu" "$calib" sweep --data "$VAL" --shift "$SHIFT_DIR"/*.h5 \
      --out "$out" --jobs 2 "${sweep_args[@]}" "${flags[@]}" >/dev/null 2>&1
    end=$(date +%s%N)
    echo "$(( (end - start) / 1000000 )) $(awk '{ print ($1 + $2) * 1000, $3 / 1024 }' "$work/cpu")" >>"$work/$kind.times"
    if [ "$kind" = ablation ]; then disk=$(du -sm "$out/estimators" | cut -f1); fi
    [ "$run" = "$runs" ] || rm -rf "$out"  # the last run's results stay in WORKDIR
  done
done
awk -v load="$(cut -d' ' -f1-3 /proc/loadavg)" -v disk="$disk" "$awk_median"'
  FNR == 1 { file++ }
  file == 1 { pw[FNR] = $1; pc[FNR] = $2; pr[FNR] = $3; k = FNR }
  file == 2 { aw[FNR] = $1; ac[FNR] = $2; ar[FNR] = $3 }
  END {
    mpw = median(pw, k); mpc = median(pc, k); maw = median(aw, k); mac = median(ac, k)
    printf "sweep: %.1f s wall, %.1f s CPU, peak RSS %.0f MB; with the ablation: %.1f s wall, %.1f s CPU, peak RSS %.0f MB;", mpw / 1000, mpc / 1000, median(pr, k), maw / 1000, mac / 1000, median(ar, k)
    printf " ratio %.2f wall, %.2f CPU; DIR/estimators %d MB (medians of %d runs; load at the end %s)\n", maw / mpw, mac / mpc, disk, k, load
  }' "$work/plain.times" "$work/ablation.times"
