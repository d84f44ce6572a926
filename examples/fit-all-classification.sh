#!/usr/bin/env bash
# Fits every confidence calibrator x scope by each route that applies to it
# on a validation file's calibration part at the default threshold grid, then
# evaluates them side by side on its test part and on a shifted split.
# Usage: examples/fit-all-classification.sh VAL.h5 SHIFT.h5 OUTDIR
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
calib=${CALIB_BIN:-$root/build/bin/calib}
val=$1 shift_file=$2 out=$3
mkdir -p "$out"
artefacts=()
for scope in global classwise; do
  for method in TS PS DA-TS DA-PS IR HB DA-IR; do
    case $method in
      TS|PS|DA-TS|DA-PS) fitters="auto de nlopt ceres" ;;
      DA-IR) fitters="auto de nlopt" ;;
      *) fitters="closed-form" ;;  # IR, HB: no fitter searches them, so no --fitter
    esac
    for fitter in $fitters; do
      a="$out/$method-$scope-$fitter.json"
      route=(--fitter "$fitter")
      [ "$fitter" = closed-form ] && route=()
      start=$(date +%s.%N)
      "$calib" fit --data "$val" --task cls --method "$method" --scope "$scope" \
        "${route[@]}" --out "$a" --quiet
      printf '%-6s %-9s %-5s %6.1f s\n' "$method" "$scope" "$fitter" "$(echo "$(date +%s.%N) - $start" | bc -l)"
      artefacts+=(--artefact "$a")
    done
  done
done
"$calib" evaluate --data "$val" --part test "${artefacts[@]}" --json "$out/val-test.json"
"$calib" evaluate --data "$shift_file" "${artefacts[@]}" --json "$out/shift.json"
