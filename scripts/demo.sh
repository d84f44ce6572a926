#!/usr/bin/env bash
# The main job: set up, build the calib program (no tests, no benchmarks),
# synthesise the default simulated detector's raw predictions and ground truth
# (with query features) into data/, fit a gda query density, match every split
# and score its density with the model (data/matched/), print the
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
# --raw: each split's raw predictions and ground truth too (data/raw/);
# --query-features: each detection's query feature and the training split's
# (data/features/train.h5).
"$calib" synth --out "$data" --raw --query-features
echo
# The query density (docs/density.md): gda fitted on the training true
# positives' queries. Then each split's raw predictions are matched to its
# ground truth as the nuScenes devkit does (docs/detection-metrics.md), and
# the kept predictions' density scored from their queries by that model, into
# data/matched/: the files the evaluation and the sweep read, whose
# /ground_truth gives the tables their mAP and NDS.
"$calib" density fit --features "$data/features/train.h5" --estimator gda --out "$data/density-gda.h5"
mkdir -p "$data/matched/shift"
for raw in "$data/raw/val.h5" "$data"/raw/shift/*.h5; do
  "$calib" match --pred "$raw" --density-model "$data/density-gda.h5" --out "$data/matched/${raw#"$data/raw/"}"
done
echo
"$calib" evaluate --data "$data/matched/val.h5" --part test --thresholds 0.05:0.60:0.05 \
  --json "$data/val-test-uncalibrated.json"
echo
# The default route, auto (docs/fitting.md): Newton from several starts on
# the smooth objectives, never above DE's optimum. The gamma ablation: every
# density-aware method at gamma 0.1 ... 0.5 (0.2, the classification
# default, and 0.3, the regression default, among them). --bootstrap 200:
# every figure with its 95 % interval over resamples of the frames, and the
# tables' better/worse marks only where the paired interval excludes 0
# (docs/sweep.md, "Intervals").
"$calib" sweep --data "$data/matched/val.h5" --shift "$data"/matched/shift/*.h5 --out "$results" \
  --jobs 2 --gamma 0.1,0.2,0.3,0.4,0.5 --bootstrap 200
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
