#!/bin/bash
# docs/density.md "End to end" (generates that table): calib synth with query
# features, a gda density fitted on the training true positives and scored
# on every split, PS, DA-PS, IR and DA-IR fitted on the scored validation
# split and their D-ECE (%) on each severity-3 split.
# Usage: scripts/density-end-to-end.sh [DIR [SAMPLES [SHIFT_SAMPLES [D]]]]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
C=${CALIB_BUILD_DIR:-$root/build}/bin/calib
D=${1:-${TMPDIR:-/tmp}/calib-density-e2e}
S=${2:-6000}; SS=${3:-1000}; DIM=${4:-32}
rm -rf "$D"; mkdir -p "$D"
$C synth --out $D --samples $S --shift-samples $SS --query-dim $DIM > $D/synth.log
$C density fit --features $D/features/train.h5 --estimator gda --quiet --out $D/gda.h5
$C density score --model $D/gda.h5 --data $D/val.h5 --out $D/val.scored.h5 --quiet
for f in $D/shift/*-3.h5; do $C density score --model $D/gda.h5 --data $f --out ${f%.h5}.scored.h5 --quiet; done
for m in PS DA-PS IR DA-IR; do
  $C fit --data $D/val.scored.h5 --task cls --method $m --scope global --thresholds 0.1 --quiet --out $D/$m.json
done
for f in $D/shift/*-3.scored.h5; do
  line=$(basename $f)
  for m in PS DA-PS IR DA-IR; do
    v=$($C evaluate --data $f --part all --thresholds 0.1 --artefact $D/$m.json --json - --no-curves | /usr/bin/python3 -c 'import json,sys; print("%.3f" % json.load(sys.stdin)["metrics"]["dece"])')
    line="$line $m=$v"
  done
  echo $line
done
