#!/usr/bin/env python3
"""Calibration of fitters/src/fit_cost.cpp from a sweep folder.

Reads DIR/artefacts/*.json (each fit record: rows n, evaluations,
generations, seconds) and DIR/sweep.log, and prints per route (task,
method, fitter) the mean seconds per row and evaluation, the mean
evaluations and DE generations per fit (per output for regression), and
each job's measured seconds against its share. The constants of
fit_cost.cpp are these figures rounded; only their ratios matter.

Usage: benchmarks/fit_cost.py DIR
"""
import collections
import json
import math
import pathlib
import sys


def fits_of(artefact):
    """(n, evaluations, generations, seconds) of every single fit."""
    reg = artefact["task"] == "regression"
    outputs = 7 if reg else 1
    for f in artefact["fits"]:
        classes = [c for c in f.get("classes", {}).values() if c.get("fit")]
        total = f["fit"]
        g = [total["evaluations"], total["generations"], total["seconds"]]
        for c in classes:  # class-wise: the record holds the totals
            g = [g[0] - c["fit"]["evaluations"], g[1] - c["fit"]["generations"], g[2] - c["fit"]["seconds"]]
        records = [(f["n"], *g)] + [(c["n"], c["fit"]["evaluations"], c["fit"]["generations"],
                                     c["fit"]["seconds"]) for c in classes]
        for n, e, gen, s in records:
            yield n, e / outputs, gen / outputs, s / outputs, total.get("fitter")


def main(folder):
    folder = pathlib.Path(folder)
    routes = collections.defaultdict(lambda: [0.0, 0.0, 0.0, 0.0, 0, 0.0])
    for path in sorted((folder / "artefacts").glob("*.json")):
        a = json.loads(path.read_text())
        for n, e, gen, s, fitter in fits_of(a):
            key = (a["task"], a["method"], fitter)
            r = routes[key]
            log = math.log2(n + 1) if a["method"] in ("DA-IR", "IR", "HB") else 1.0
            r[0] += s
            r[1] += n * e * log
            r[2] += e
            r[3] += gen
            r[4] += 1
            r[5] += n
    print("task         method  fitter   fits  mean n   evals/fit  gens/fit  s/(row*eval[*log2 n])")
    for (task, method, fitter), (s, work, e, gen, count, n) in sorted(routes.items()):
        print(f"{task:12s} {method:7s} {fitter:7s} {count:5d} {n / count:8.0f} {e / count:10.1f} "
              f"{gen / count:9.1f}  {s / work if work else 0:.3e}")
    log = folder / "sweep.log"
    if log.exists():
        jobs = [(float(line.split()[3]), line.split()[2]) for line in log.read_text().splitlines()]
        total = sum(s for s, _ in jobs)
        print(f"\njobs by measured seconds (sum {total:.1f} s)")
        for s, job in sorted(jobs, reverse=True):
            print(f"  {job:32s} {s:8.2f} s {100 * s / total:5.1f} %")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
