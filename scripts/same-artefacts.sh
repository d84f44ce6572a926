#!/usr/bin/env bash
# Fits every method x scope x fitter with two calib binaries on the same
# detections file and checks that the artefacts are the same bytes but for
# the recorded wall times ("seconds"): the check that a change to how
# settings are parsed or checked (docs/choices.md, "Flags and fingerprints")
# changed no fit. IR and HB take no fitter; DA-IR and the MCA fits take
# auto, de and nlopt; ceres and auto-nll (auto) fit the regression maps under
# --objective gaussian-nll.
#
#   scripts/same-artefacts.sh OLD_CALIB NEW_CALIB DATA.h5 [WORK_DIR]
#
# Prints one line per fit and a summary; exit status 1 when any artefact
# differs or either binary fails.
set -euo pipefail
[ $# -ge 3 ] || { sed -n '2,11p' "$0"; exit 2; }
old=$1 new=$2 data=$3
work=${4:-$(mktemp -d)}
mkdir -p "$work"
cases=()
for m in TS PS DA-TS DA-PS Beta; do
  for f in auto de nlopt ceres; do cases+=("cls $m $f"); done
done
for m in IR HB; do cases+=("cls $m -"); done
for f in auto de nlopt; do cases+=("cls DA-IR $f"); done
for m in Depth TS DA-TS; do
  for f in auto de nlopt ceres auto-nll; do cases+=("reg $m $f"); done
done
same=0 differ=0
for c in "${cases[@]}"; do
  read -r task method fitter <<<"$c"
  for scope in global classwise; do
    route=()
    [ "$fitter" != - ] && route=(--fitter "${fitter%-nll}")
    [ "$task" = reg ] && { [ "$fitter" = ceres ] || [ "$fitter" = auto-nll ]; } && route+=(--objective gaussian-nll)
    id="$task-$method-$scope-$fitter"
    for side in old new; do
      bin=$old
      [ $side = new ] && bin=$new
      "$bin" fit --data "$data" --task "$task" --method "$method" --scope "$scope" "${route[@]}" \
        --seed 7 --quiet --out "$work/$id.$side.json"
    done
    if /usr/bin/python3 - "$work/$id.old.json" "$work/$id.new.json" <<'PY'
import json, sys
def strip(d):
    if isinstance(d, dict):
        return {k: strip(v) for k, v in d.items() if k != "seconds"}
    if isinstance(d, list):
        return [strip(v) for v in d]
    return d
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
sys.exit(0 if a == b else 1)
PY
    then
      # Byte for byte once the wall times are blanked.
      if cmp -s <(sed -E 's/"seconds": ?[-0-9.eE+]+/"seconds": 0/g' "$work/$id.old.json") \
                <(sed -E 's/"seconds": ?[-0-9.eE+]+/"seconds": 0/g' "$work/$id.new.json"); then
        echo "same    $id"
        same=$((same + 1))
        continue
      fi
    fi
    echo "DIFFERS $id ($work/$id.old.json, $work/$id.new.json)"
    differ=$((differ + 1))
  done
done
echo "same-artefacts: $same same, $differ different ($data)"
[ "$differ" -eq 0 ]
