#!/usr/bin/env bash
# DA-IR old vs new: the 12-threshold fit (DE, global and class-wise) by two
# calib binaries on the default data, RUNS times each (wall and CPU seconds,
# medians), then both artefacts of each scope side by side: per-threshold
# objective values and calib evaluate's D-ECE and LaECE on the test part.
# Usage: benchmarks/dair_compare.sh OLD_CALIB NEW_CALIB DATA_DIR OUT_DIR [RUNS] [NEW_FLAGS...]
set -euo pipefail
old=$1 new=$2 data=$3 out=$4 runs=${5:-3}
shift $(( $# < 5 ? $# : 5 ))
mkdir -p "$out"
for scope in global classwise; do
  for which in old new; do
    bin=$old extra=()
    if [ "$which" = new ]; then bin=$new extra=("$@"); fi
    for r in $(seq "$runs"); do
      /usr/bin/time -f "%e %U %S" -o "$out/$which-$scope-$r.time" \
        "$bin" fit --data "$data/val.h5" --task cls --method DA-IR --scope "$scope" --fitter de \
        ${extra[@]+"${extra[@]}"} --out "$out/$which-$scope.json" --quiet
      echo "$which $scope run $r: $(cat "$out/$which-$scope-$r.time") (wall user sys s); load $(cut -d' ' -f1 /proc/loadavg)"
    done
  done
  for which in old new; do
    "$new" evaluate --data "$data/val.h5" --part test --artefact "$out/$which-$scope.json" \
      --json "$out/eval-$which-$scope.json" --no-curves > /dev/null
  done
done
/usr/bin/python3 - "$out" "$runs" <<'PY'
import json, statistics, sys
out, runs = sys.argv[1], int(sys.argv[2])
for scope in ("global", "classwise"):
    t = {w: [list(map(float, open(f"{out}/{w}-{scope}-{r}.time").read().split()[:2])) for r in range(1, runs + 1)]
         for w in ("old", "new")}
    med = {w: (statistics.median(x[0] for x in t[w]), statistics.median(x[1] for x in t[w])) for w in t}
    print(f"{scope}: wall median old {med['old'][0]:.2f} s, new {med['new'][0]:.2f} s ({med['old'][0] / med['new'][0]:.1f}x); "
          f"user median old {med['old'][1]:.2f} s, new {med['new'][1]:.2f} s ({med['old'][1] / med['new'][1]:.1f}x)")
    a = {w: json.load(open(f"{out}/{w}-{scope}.json")) for w in ("old", "new")}
    worst = 0.0
    print(" threshold  objective old        objective new        new - old   evals old/new")
    for fo, fn in zip(a["old"]["fits"], a["new"]["fits"]):
        vo, vn = fo["fit"]["objective_value"], fn["fit"]["objective_value"]
        worst = max(worst, vn - vo)
        print(f"  {fo['threshold']:.2f}      {vo:.12f}   {vn:.12f}   {vn - vo:+.3e}   {fo['fit']['evaluations']}/{fn['fit']['evaluations']}")
    print(f" largest objective increase new - old: {worst:+.3e}")
    ev = {w: json.load(open(f"{out}/eval-{w}-{scope}.json")) for w in ("old", "new")}
    for m in ("dece", "laece"):
        o, n = ev["old"]["metrics"][m], ev["new"]["metrics"][m]
        per = [(t["threshold"], t["metrics"][m], u["metrics"][m])
               for t, u in zip(ev["old"]["per_threshold"], ev["new"]["per_threshold"])]
        big = max(per, key=lambda r: abs(r[2] - r[1]))
        print(f" {m} (test part, %): mean over thresholds old {o:.4f} new {n:.4f} ({n - o:+.4f}); "
              f"largest per-threshold change at {big[0]:.2f}: {big[1]:.4f} -> {big[2]:.4f} ({big[2] - big[1]:+.4f})")
PY
