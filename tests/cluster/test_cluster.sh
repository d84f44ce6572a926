#!/usr/bin/env bash
# ctest cluster_slurm / cluster_parallel: a sweep run as shards under a real
# engine equals the single-process sweep, metrics files byte for byte and the
# report's tables.
# usage: test_cluster.sh slurm|parallel CALIB_BINARY WORK_DIR
#   slurm:    a one-node SLURM cluster (slurm_cluster.sh) runs sweep_array.sbatch
#             as `sbatch --wait --array=1-3`
#   parallel: GNU parallel runs sweep_parallel.sh, 3 shards 2 at a time
# Exits 77 (ctest: skipped), saying why, where the engine is not installed.
set -euo pipefail
engine=$1
calib=$2
work=$3
here=$(cd "$(dirname "$0")" && pwd)
skip() { echo "cluster_$engine: SKIPPED: $*" >&2; exit 77; }
started=$(date +%s.%N)

case "$engine" in
  slurm)
    # shellcheck source=slurm_cluster.sh
    source "$here/slurm_cluster.sh"
    missing=$(slurm_missing)
    [ -z "$missing" ] || skip "needs $missing (bash scripts/install-deps.sh --test installs slurm-wlm and munge)"
    ;;
  parallel)
    command -v parallel >/dev/null 2>&1 || skip "GNU parallel is not installed (bash scripts/install-deps.sh --test installs it)"
    ;;
  *) echo "usage: test_cluster.sh slurm|parallel CALIB_BINARY WORK_DIR" >&2; exit 2 ;;
esac

rm -rf "$work"
mkdir -p "$work/bin"
ln -s "$calib" "$work/bin/calib"  # the scripts call `calib` from PATH, as a user's would
export PATH=$work/bin:$PATH
cd "$work"
# Small, and still every kind of job: the uncalibrated one, a smooth map in
# both scopes with a density-aware one at two gammas, an isotonic map and a
# regression map (11 jobs over the validation split and 2 shifted splits).
calib synth --out data --samples 200 --shift-samples 80 --seed 4 >/dev/null
find data/shift -name '*.h5' ! -name fog-3.h5 ! -name snow-1.h5 -delete
export CALIB_SWEEP_ARGS="--methods cls:TS,cls:DA-TS,cls:IR,reg:TS --thresholds 0.1,0.3 --gamma 0.1,0.2 --fitter ceres"

# The reference: one process, every job, in a folder laid out as the shards' one.
mkdir -p single run
cp -r data single/
cp -r data run/
(
  cd single
  # shellcheck disable=SC2086
  calib sweep --data data/val.h5 --shift data/shift/*.h5 --out results $CALIB_SWEEP_ARGS --jobs 2 >"$work/single.log"
  calib report results >/dev/null
)
cd run
if [ "$engine" = slurm ]; then
  trap slurm_stop EXIT
  slurm_start "$work/slurm"
  cp "$here/sweep_array.sbatch" .
  mkdir -p logs
  sbatch --wait --array=1-3 sweep_array.sbatch >"$work/sbatch.log" 2>&1 ||
    { cat "$work/sbatch.log" logs/* >&2; echo "FAIL: the job array failed" >&2; exit 1; }
  tasks=$(ls logs/calib-sweep-*_*.out | wc -l)
  [ "$tasks" -eq 3 ] || { echo "FAIL: $tasks task logs, expected 3" >&2; exit 1; }
  slurm_stop
  trap - EXIT
  shard_logs=$(ls "$work"/run/logs/calib-sweep-*_*.out)
else
  bash "$here/sweep_parallel.sh" 3 2 >"$work/parallel.log" 2>&1 ||
    { cat "$work/parallel.log" >&2; echo "FAIL: parallel failed" >&2; exit 1; }
  shard_logs=$work/parallel.log
fi
calib report results >/dev/null
cd "$work"

# Every shard ran its slice, the slices cover the jobs once, and the results
# are the single process's.
# shellcheck disable=SC2086
shards=$(grep -h "calib sweep: shard" $shard_logs | sort -u | wc -l)
[ "$shards" -eq 3 ] || { echo "FAIL: $shards shards reported, expected 3" >&2; exit 1; }
# shellcheck disable=SC2086
ran=$(grep -ho "ran [0-9]* of" $shard_logs | awk '{s += $2} END {print s}')
total=$(grep -o "ran [0-9]* of [0-9]* jobs" single.log | awk '{print $4}')
[ "$ran" = "$total" ] || { echo "FAIL: the shards ran $ran jobs, the single process $total" >&2; exit 1; }
if ! diff -r single/results/metrics run/results/metrics >diff.log; then
  head -20 diff.log >&2
  echo "FAIL: the shards' metrics differ from the single process's" >&2
  exit 1
fi
files=$(ls single/results/metrics/*.json | wc -l)
for table in single/results/report/*.csv single/results/report/*.md single/results/report/*.tex; do
  cmp "$table" "run/results/report/$(basename "$table")" ||
    { echo "FAIL: report table $(basename "$table") differs" >&2; exit 1; }
done
seconds=$(awk "BEGIN {printf \"%.1f\", $(date +%s.%N) - $started}")
echo "cluster_$engine: $total jobs in 3 shards; $files metrics files and $(ls single/results/report/*.csv | wc -l) report tables equal the single-process run (${seconds} s)"
