#!/usr/bin/env bash
# ctest report_browser: a small sweep (2 thresholds), its metrics files'
# size, the report rendered in headless Chromium (DOM against the metrics
# files, screenshot not blank), and a report over an artefact whose grid no
# longer matches (left out with a note, no crash).
# usage: test_report_browser.sh CALIB_BINARY WORK_DIR
set -euo pipefail
calib=$1
work=$2
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v chromium >/dev/null 2>&1; then
  echo "report_browser: chromium is not installed; run: bash scripts/install-deps.sh --test" >&2
  exit 1
fi
rm -rf "$work"
mkdir -p "$work"
cd "$work"
# From raw predictions (matched by the sweep), so that the tables carry mAP and NDS.
# With query features, for the density estimator ablation's table (gda only: cheap).
"$calib" synth --out data --samples 300 --shift-samples 150 --raw --query-features >/dev/null
"$calib" sweep --data data/raw/val.h5 --shift data/raw/shift/fog-*.h5 data/raw/shift/snow-*.h5 --out res \
  --thresholds 0.1,0.3 --gamma 0.1,0.2 --fitter ceres --jobs 2 \
  --methods cls:TS,cls:DA-TS,cls:IR,cls:DA-IR,cls:HB,reg:Depth,reg:TS,reg:DA-TS --bootstrap 30 \
  --density-estimators gda --train-features data/features/train.h5 --ablation-methods cls:DA-TS,cls:DA-IR \
  2>/dev/null | tail -1

# Compact metrics files: under 100 kB on average, no per-class curves unless asked.
files=$(ls res/metrics/*.json | wc -l)
bytes=$(cat res/metrics/*.json | wc -c)
echo "report_browser: $files metrics files, $((bytes / files)) bytes on average"
[ $((bytes / files)) -lt 100000 ] || { echo "FAIL: metrics files average $((bytes / files)) bytes" >&2; exit 1; }
if grep -q '"curves"' res/metrics/uncalibrated__val-test.json; then
  echo "FAIL: per-class curves without --full-curves" >&2; exit 1
fi
"$calib" sweep --data data/val.h5 --out full --thresholds 0.1,0.3 --methods cls:TS --scopes global \
  --fitter ceres --full-curves >/dev/null 2>&1
grep -q '"curves":{"coverage"' full/metrics/cls-TS-global__val-test.json ||
  { echo "FAIL: --full-curves wrote no per-class curves" >&2; exit 1; }

"$calib" report res >/dev/null
page="file://$work/res/report/index.html"
browser=(chromium --headless --no-sandbox --disable-gpu --disable-background-networking
  --disable-component-update --disable-sync --no-first-run --enable-logging=stderr --v=0)
profile=$(mktemp -d)
timeout 180 "${browser[@]}" --user-data-dir="$profile" --dump-dom "$page" >dom.html 2>chromium-dom.log
rm -rf "$profile"
profile=$(mktemp -d)
timeout 180 "${browser[@]}" --user-data-dir="$profile" --screenshot="$work/first-screen.png" \
  --window-size=1400,900 "$page" >/dev/null 2>chromium-shot.log
rm -rf "$profile"
cat chromium-dom.log chromium-shot.log >chromium.log
python3 "$here/check_report.py" dom.html res first-screen.png chromium.log

# An artefact refitted on another grid: the report leaves its curves out and says so.
"$calib" fit --data data/val.h5 --task reg --method TS --scope global --thresholds 0.5 \
  --out res/artefacts/reg-TS-global.json >/dev/null
"$calib" report res >/dev/null
grep -q "reg-TS-global: the artefact has no fit at threshold 0.1" res/report/index.html ||
  { echo "FAIL: no note on the artefact without a fit at 0.1" >&2; exit 1; }
echo "report_browser: passed"
