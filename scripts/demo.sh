#!/usr/bin/env bash
# The main job: set up, build the calib program (no tests, no benchmarks),
# synthesise the default simulated detector caches into data/, print the
# uncalibrated detector's calibration on the test part of the validation
# split, then sweep every method x scope (fitted on the calibration part,
# evaluated on the test part and on all 24 shifted splits) and write the
# report: headline tables on the terminal, tables and charts in
# results/report/, and export two calibrators for deployment into
# results/deploy/. Times are in the README; a re-run resumes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
data=${CALIB_DATA_DIR:-$root/data}
results=${CALIB_RESULTS_DIR:-$root/results}
bash "$root/scripts/build.sh"
calib="$build/bin/calib"
"$calib" synth --out "$data"
echo
"$calib" evaluate --data "$data/val.h5" --part test --thresholds 0.05:0.60:0.05 \
  --json "$data/val-test-uncalibrated.json"
echo
# The default route, auto (docs/fitting.md): Newton from several starts on
# the smooth objectives, never above DE's optimum. The gamma ablation: every
# density-aware method at gamma 0.1 ... 0.5 (0.2, the classification
# default, and 0.3, the regression default, among them).
"$calib" sweep --data "$data/val.h5" --shift "$data"/shift/*.h5 --out "$results" \
  --jobs 2 --gamma 0.1,0.2,0.3,0.4,0.5
echo
"$calib" report "$results"
echo
# The deployable form of the density-aware calibrators at threshold 0.3
# (docs/deployment.md): a minimal JSON for calib/runtime.hpp and a C++ header.
mkdir -p "$results/deploy"
for id in cls-DA-IR-classwise-g0.2 reg-DA-TS-classwise-g0.3; do
  "$calib" export --artefact "$results/artefacts/$id.json" --format json --threshold 0.3 \
    --out "$results/deploy/$id.json"
  "$calib" export --artefact "$results/artefacts/$id.json" --format c-header --threshold 0.3 \
    --namespace "$(echo "$id" | tr -- '-.' '__')" --out "$results/deploy/$id.hpp"
done
echo
echo "report: $results/report/index.html (tables and charts, docs/report.md), $results/report/tables.md (tables)"
echo "deploy: $results/deploy/ (calib export; docs/deployment.md)"
