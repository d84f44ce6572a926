#!/usr/bin/python3
"""Which of the report's (better)/(worse) marks survive the bootstrap: for a
sweep run with --bootstrap B (scripts/demo.sh), every density-aware result of
the val test part against its naive method on the in-distribution tables'
figures, as Markdown (the section of docs/results-simulated.md).

    /usr/bin/python3 scripts/bootstrap_marks.py RESULTS_DIR

A mark by the figures alone (what the report showed before intervals) is
"better" where a < b; it survives where the paired interval of a - b lies
below 0 ("worse": above 0), as the report's tables now mark it.
"""

import glob
import json
import os
import sys

FIGURES = {"classification": ["dece", "laece", "laace"], "regression": ["mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"]}


def main():
    results = sys.argv[1]
    files = sorted(glob.glob(os.path.join(results, "metrics", "*__val-test.json")))
    docs = [json.load(open(p)) for p in files]
    counts = {"marked": 0, "kept": 0}
    rows = []
    for d in docs:
        a = d.get("artefact")
        if not a or not a["method"].startswith("DA-"):
            continue
        for c in d.get("comparisons", []):
            if c["b"] == "uncalibrated" or c["metric"] not in FIGURES[a["task"]]:
                continue
            diff, iv = c["difference"], c["interval"]
            if diff is None:
                continue
            before = "better" if diff < 0 else "worse"
            now = "-" if iv is None else "better" if iv[1] < 0 else "worse" if iv[0] > 0 else "no clear difference"
            counts["marked"] += 1
            counts["kept"] += now == before
            rows.append((a["task"], a["method"], a["scope"], a["gamma"], c["b"], c["metric"], d["metrics"][c["metric"]],
                         diff, iv, c["share_a_better"], before, now))
    boot = docs[0]["bootstrap"]
    print("%d of %d marks survive (%d resamples of %d frames, %g %% %s intervals, seed %d)\n"
          % (counts["kept"], counts["marked"], boot["replicates"], boot["frames"], 100 * boot["confidence"],
             boot["interval"], boot["seed"]))
    print("| task | method | scope | gamma | against | figure | a | a - b | interval | a better in | "
          "mark by the figures | mark now |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for task, method, scope, gamma, b, metric, value, diff, iv, share, before, now in rows:
        ivt = "-" if iv is None else "[%.3f, %.3f]" % (iv[0], iv[1])
        print("| %s | %s | %s | %g | %s | %s | %.3f | %+.3f | %s | %.0f %% | %s | %s |"
              % ("cls" if task == "classification" else "reg", method, scope, gamma, b, metric, value, diff, ivt, 100 * share, before, now))


if __name__ == "__main__":
    main()
