#!/usr/bin/env bash
# The main job: set up, build, synthesise the default simulated detector
# caches into data/ and print the uncalibrated detector's calibration on the
# test part of the validation split at the paper's threshold grid.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${CALIB_BUILD_DIR:-$root/build}
data=${CALIB_DATA_DIR:-$root/data}
bash "$root/scripts/build.sh"
calib="$build/bin/calib"
"$calib" synth --out "$data"
echo
"$calib" evaluate --data "$data/val.h5" --part test --thresholds 0.05:0.60:0.05 \
  --json "$data/val-test-uncalibrated.json"
