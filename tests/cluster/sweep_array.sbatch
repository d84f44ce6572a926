#!/bin/bash
# calib sweep as a SLURM job array: array task K of N runs shard K/N of the
# sweep, and every shard writes into one results folder (a shared file
# system). From the folder that holds data/:
#   sbatch --wait --array=1-3 sweep_array.sbatch && calib report results
# CALIB_SWEEP_ARGS (exported to the job by sbatch) narrows the sweep, e.g.
# "--methods cls:TS,cls:DA-TS --thresholds 0.1,0.3"; the default is all of it.
# tests/cluster/test_cluster.sh runs this very file on a one-node cluster.
#SBATCH --job-name=calib-sweep
#SBATCH --output=logs/%x-%A_%a.out
#SBATCH --cpus-per-task=1
set -euo pipefail
# shellcheck disable=SC2086  # the extra arguments are split on purpose
calib sweep --data data/val.h5 --shift data/shift/*.h5 --out results ${CALIB_SWEEP_ARGS:-} \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}"
