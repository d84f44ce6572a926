#!/bin/bash
# calib sweep spread over GNU parallel: N shards, at most J at a time, all
# writing into one results folder. From the folder that holds data/:
#   bash sweep_parallel.sh 3 2 && calib report results
# CALIB_SWEEP_ARGS narrows the sweep as in sweep_array.sbatch; parallel's
# --sshlogin spreads the same command over hosts that share the folder.
# tests/cluster/test_cluster.sh runs this very file.
set -euo pipefail
shards=${1:?usage: sweep_parallel.sh SHARDS [JOBS]}
jobs=${2:-$shards}
# shellcheck disable=SC2086
parallel --halt now,fail=1 -j "$jobs" \
  calib sweep --data data/val.h5 --shift data/shift/*.h5 --out results ${CALIB_SWEEP_ARGS:-} \
  --jobs 1 --shard {}/"$shards" ::: $(seq 1 "$shards")
