#!/usr/bin/env bash
# Fits every variance calibrator x scope (MCA objective, by FITTER: auto by
# default, or de) on a validation file's calibration part at the default threshold
# grid, then evaluates them side by side on its test part and a shifted split.
# Usage: examples/fit-all-regression.sh VAL.h5 SHIFT.h5 OUTDIR [FITTER]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
val=$1 shift_file=$2 out=$3 fitter=${4:-auto}
mkdir -p "$out"
artefacts=()
for scope in global classwise; do
  for method in Depth TS DA-TS; do
    a="$out/reg-$method-$scope-$fitter.json"
    start=$(date +%s.%N)
    "$calib" fit --data "$val" --task reg --method "$method" --scope "$scope" --fitter "$fitter" \
      --out "$a" --quiet
    printf '%-6s %-9s %-5s %6.1f s\n' "$method" "$scope" "$fitter" "$(echo "$(date +%s.%N) - $start" | bc -l)"
    artefacts+=(--artefact "$a")
  done
done
"$calib" evaluate --data "$val" --part test "${artefacts[@]}" --json "$out/val-test.json"
"$calib" evaluate --data "$shift_file" "${artefacts[@]}" --json "$out/shift.json"
