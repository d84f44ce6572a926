#!/usr/bin/env bash
# What --bootstrap costs the main job's sweep (issue 29, "Done when": within
# 1.5x of the sweep without): scripts/demo.sh's `calib sweep` (the default
# data of `calib synth`, every shifted split, every method x scope, the gamma
# ablation 0.1 ... 0.5, --jobs 2) without and with `--bootstrap 200`, run in
# turn (run 1 of each, then run 2 of each: a drift of the machine's speed
# falls on both alike), each into a fresh --out folder so that nothing is
# kept. Prints the median wall and CPU time (user + system) of each and the
# ratio of the medians. A fresh sweep refits every artefact, so the ratio is
# that of the whole job, fits included, as the main job runs it. The last
# run's folders (out-plain-RUNS, out-boot-RUNS) stay in WORKDIR.
# Usage: benchmarks/sweep_bootstrap_cost.sh [RUNS] [WORKDIR]
#   REPLICATES (200) the resamples, SWEEP_ARGS extra sweep flags (e.g.
#   "--methods cls:TS,cls:DA-TS --gamma 0.2" for a quick check); CALIB_BIN
#   the binary; DATA a folder of val.h5 and shift/*.h5 to sweep instead of
#   `calib synth`'s (the main job's: scripts/demo.sh's data/matched, whose
#   matched predictions carry density and ground truth).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
runs=${1:-3}
# shellcheck source=benchmarks/lib.sh
source "$root/benchmarks/lib.sh"
work_dir "${2:-}"
replicates=${REPLICATES:-200}
read -r -a extra_args <<<"${SWEEP_ARGS:---gamma 0.1,0.2,0.3,0.4,0.5}"

echo "machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); runs: $runs; binary: $calib"
data=${DATA:-$work/data}
[ -f "$data/val.h5" ] || "$calib" synth --out "$data" >/dev/null
: >"$work/plain.times" && : >"$work/boot.times"
for run in $(seq "$runs"); do
  for kind in plain boot; do
    flags=()
    [ "$kind" = boot ] && flags=(--bootstrap "$replicates")
    out=$work/out-$kind-$run
    rm -rf "$out"
    start=$(date +%s%N)
    /usr/bin/time -f '%U %S' -o "$work/cpu" "$calib" sweep --data "$data/val.h5" \
      --shift "$data"/shift/*.h5 --out "$out" --jobs 2 "${extra_args[@]}" "${flags[@]}" >/dev/null 2>&1
    end=$(date +%s%N)
    echo "$(( (end - start) / 1000000 )) $(awk '{ print ($1 + $2) * 1000 }' "$work/cpu")" >>"$work/$kind.times"
    [ "$run" = "$runs" ] || rm -rf "$out"  # the last run's results stay in WORKDIR
  done
done
awk -v reps="$replicates" -v load="$(cut -d' ' -f1-3 /proc/loadavg)" "$awk_median"'
  FNR == 1 { file++ }
  file == 1 { pw[FNR] = $1; pc[FNR] = $2; k = FNR }
  file == 2 { bw[FNR] = $1; bc[FNR] = $2 }
  END {
    mpw = median(pw, k); mpc = median(pc, k); mbw = median(bw, k); mbc = median(bc, k)
    printf "sweep: %.1f s wall, %.1f s CPU; --bootstrap %d: %.1f s wall, %.1f s CPU;", mpw / 1000, mpc / 1000, reps, mbw / 1000, mbc / 1000
    printf " ratio %.2f wall, %.2f CPU (medians of %d runs; load at the end %s)\n", mbw / mpw, mbc / mpc, k, load
  }' "$work/plain.times" "$work/boot.times"
