#!/usr/bin/env bash
# What --refit-bootstrap R costs a sweep (issue 29 item 5): the sweep without
# and with it, in turn in one run, by benchmarks/sweep_bootstrap_cost.sh
# (medians of wall and CPU time, their ratio). A refit is a whole fit of the
# job on a resample and one more evaluation of every split, so the extra cost
# is R x (the fits + the artefacts' evaluations): measure it at a small R
# and scale (docs/sweep.md, "Refit spread", gives the main job's figures).
# Usage: benchmarks/sweep_refit_cost.sh [RUNS] [WORKDIR]
#   REFITS (20) R; DATA, SWEEP_ARGS, CALIB_BIN as sweep_bootstrap_cost.sh.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
WITH_FLAGS="--refit-bootstrap ${REFITS:-20}" exec bash "$root/benchmarks/sweep_bootstrap_cost.sh" "$@"
