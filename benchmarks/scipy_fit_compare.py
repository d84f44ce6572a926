#!/usr/bin/python3
"""calib fit against scipy's differential_evolution on the same problems, in
one run: TS, PS, DA-TS and DA-PS, global and class-wise, over a threshold
grid, DE at scipy's defaults on both sides (popsize 15, tol 0.01, mutation
(0.5, 1), recombination 0.7, Latin hypercube, immediate updating, polish:
L-BFGS-B in scipy, calib's Ceres L-BFGS). It times scipy's fits alone (no
reading, no selection, no standardisation) and calib's whole processes
(`calib fit`, reading and hashing the file, writing the artefact), and
compares the objective values each reaches. A second table says what bounds
the ratio: the row-evaluations each side made (rows times evaluations, summed
over the fits), calib's throughput per core-second of its processes, and the
share of calib's DE trials accepted (an accepted trial's energy joins the
population, so it needs its full evaluation whatever screens the rejected
ones); and the throughput per core that --target-ratio would need of
calib's row-evaluations on --cores cores with no fixed cost at all.

Usage: benchmarks/scipy_fit_compare.py CALIB_BINARY VAL.h5 [--thresholds A:B:S]
       [--calib-fraction F] [--runs R] [--configs TS:global,DA-PS:classwise,...]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np
from scipy.optimize import differential_evolution
from scipy.special import expit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_data  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("calib")
parser.add_argument("data")
parser.add_argument("--thresholds", default="0.05:0.60:0.05")
parser.add_argument("--calib-fraction", type=float, default=0.4)
parser.add_argument("--runs", type=int, default=3, help="calib runs (median); scipy runs once")
parser.add_argument("--configs", default="TS:global,PS:global,DA-TS:global,DA-PS:global,"
                    "TS:classwise,PS:classwise,DA-TS:classwise,DA-PS:classwise")
parser.add_argument("--min-class-samples", type=int, default=50)
parser.add_argument("--target-ratio", type=float, default=30.0)
parser.add_argument("--cores", type=int, default=2)
args = parser.parse_args()
gamma = 0.2

lo, hi, step = (float(v) for v in args.thresholds.split(":"))
grid = [round(lo + k * step, 10) for k in range(int(round((hi - lo) / step)) + 1)]

with h5py.File(args.data, "r") as f:
    g = f["detections"]
    sample = g["sample"][:].astype(np.int64)
    label = g["label"][:].astype(np.int64)
    logit = g["logit"][:].astype(np.float64)
    matched = g["matched"][:].astype(np.float64)
    density = g["density"][:].astype(np.float64)
    n_classes = len(f.attrs["class_names"])

# The calibration part (DESIGN section 4).
distinct = np.unique(sample)
boundary = distinct[int(math.floor(args.calib_fraction * len(distinct)))]
part = sample < boundary


def phi(x):
    return 1.0 + gamma * np.tanh(x)


MAPS = {
    "TS": (lambda p, l, z: l / p[0], [(0.05, 20.0)]),
    "PS": (lambda p, l, z: p[0] * l + p[1], [(0.01, 10.0), (-10.0, 10.0)]),
    "DA-TS": (lambda p, l, z: l / (p[0] * phi(p[1] * z)), [(0.05, 20.0), (-10.0, 10.0)]),
    "DA-PS": (lambda p, l, z: p[0] * l * phi(p[2] * z) + p[1] * phi(p[3] * z),
              [(0.01, 10.0), (-10.0, 10.0), (-10.0, 10.0), (-10.0, 10.0)]),
}


def scipy_fit(method, l, y, z, seed):
    mapping, bounds = MAPS[method]

    def nll(p):
        m = mapping(p, l, z)
        return float(np.mean(np.logaddexp(0.0, m) - y * m))

    t0 = time.perf_counter()
    r = differential_evolution(nll, bounds, seed=seed)
    return time.perf_counter() - t0, r.fun, r.nfev * len(l)


def row_evaluations(artefact, scope):
    """calib's rows x evaluations over the single fits of an artefact (a
    class-wise threshold record holds the totals of its global and class
    fits), and its DE trials: accepted, and all (from each fit's message)."""
    rows = accepted = trials = 0
    for fit in artefact["fits"]:
        fits = [c for c in fit["classes"].values() if c.get("fit")]
        total = fit["fit"]["evaluations"] - sum(c["fit"]["evaluations"] for c in fits)
        rows += fit["n"] * total + sum(c["n"] * c["fit"]["evaluations"] for c in fits)
        for record in ([fit["fit"]] if scope == "global" else [c["fit"] for c in fits]):
            m = re.search(r"(\d+) of (\d+) trials accepted", record["message"])
            if m:
                accepted += int(m.group(1))
                trials += int(m.group(2))
    return rows, accepted, trials


configs = [c.split(":") for c in args.configs.split(",")]
print(f"data {args.data}: calibration part {int(part.sum())} detections "
      f"({int((part & (expit(logit) >= grid[0])).sum())} at threshold {grid[0]}), "
      f"{len(grid)} thresholds {args.thresholds}")
print(f"{'configuration':<18} {'scipy fit s':>11} {'calib s':>9} {'ratio':>7} "
      f"{'max |dNLL|':>10} {'calib better':>12}")
total_scipy = total_calib = 0.0
worst = 0.0
costs = []  # per configuration: (name, scipy and calib row-evaluations, calib CPU s, accepted, trials)
for method, scope in configs:
    scipy_seconds, scipy_values, scipy_rows = 0.0, {}, 0
    for k, t in enumerate(grid):
        keep = part & (expit(logit) >= t)
        l, y, c = logit[keep], matched[keep], label[keep]
        z = compare_data.standardise(density[keep], c, n_classes)
        seconds, value, rows = scipy_fit(method, l, y, z, seed=k)
        scipy_seconds += seconds
        scipy_rows += rows
        scipy_values[(k, -1)] = value
        if scope == "classwise":
            for cls in range(n_classes):
                m = c == cls
                if m.sum() < args.min_class_samples:
                    continue
                seconds, value, rows = scipy_fit(method, l[m], y[m], z[m], seed=k)
                scipy_seconds += seconds
                scipy_rows += rows
                scipy_values[(k, cls)] = value
    calib_times, calib_cpu = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/a.json"
        for _ in range(args.runs):
            t0 = time.perf_counter()
            c0 = os.times()
            subprocess.run([args.calib, "fit", "--data", args.data, "--task", "cls", "--method",
                            method, "--scope", scope, "--fitter", "de", "--thresholds", args.thresholds,
                            "--calib-fraction", str(args.calib_fraction), "--out", out, "--quiet"]
                           + (["--gamma", str(gamma)] if method.startswith("DA-") else []), check=True)
            calib_times.append(time.perf_counter() - t0)
            c1 = os.times()
            calib_cpu.append(c1.children_user + c1.children_system - c0.children_user - c0.children_system)
        artefact = json.load(open(out))
    calib_rows, accepted, trials = row_evaluations(artefact, scope)
    costs.append((method + " " + scope, scipy_rows, calib_rows, statistics.median(calib_cpu),
                  accepted, trials))
    # Objective values side by side (calib records each fit's mean NLL).
    diffs, better = [], 0
    for k, fit in enumerate(artefact["fits"]):
        pairs = [((k, -1), fit["fit"]["objective_value"] if scope == "global" else None)]
        if scope == "classwise":
            pairs = []
            # Classes are keyed by name; the label is the name's index.
            for cls, name in enumerate(artefact["class_names"]):
                cf = fit["classes"].get(name)
                if cf and (k, cls) in scipy_values and not cf.get("fallback") and cf.get("fit"):
                    pairs.append(((k, cls), cf["fit"]["objective_value"]))
        for key, value in pairs:
            if value is None or key not in scipy_values:
                continue
            diffs.append(value - scipy_values[key])
            better += value <= scipy_values[key] + 1e-12
    calib_seconds = statistics.median(calib_times)
    total_scipy += scipy_seconds
    total_calib += calib_seconds
    worst = max(worst, max(abs(d) for d in diffs))
    print(f"{method + ' ' + scope:<18} {scipy_seconds:>11.2f} {calib_seconds:>9.3f} "
          f"{scipy_seconds / calib_seconds:>6.1f}x {max(abs(d) for d in diffs):>10.1e} "
          f"{better:>5}/{len(diffs):<6}")
print(f"{'all':<18} {total_scipy:>11.2f} {total_calib:>9.3f} {total_scipy / total_calib:>6.1f}x "
      f"{worst:>10.1e}")

print()
print("What bounds the ratio: row-evaluations (rows x evaluations, summed over the fits)")
print(f"{'configuration':<18} {'scipy':>9} {'calib':>9} {'calib M/s/core':>14} {'accepted':>9}")
all_rows = 0
for name, scipy_rows, calib_rows, cpu, accepted, trials in costs:
    all_rows += calib_rows
    share = f"{100.0 * accepted / trials:.0f} %" if trials else "-"
    print(f"{name:<18} {scipy_rows:>9.3g} {calib_rows:>9.3g} {calib_rows / cpu / 1e6:>14.0f} {share:>9}")
budget = total_scipy / args.target_ratio
print(f"{args.target_ratio:.0f}x: the {len(costs)} processes in {budget:.2f} s; with no fixed cost that is "
      f"{all_rows / (args.cores * budget) / 1e6:.0f} M row-evaluations/s per core on {args.cores} cores")
