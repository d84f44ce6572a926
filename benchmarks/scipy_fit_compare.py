#!/usr/bin/python3
"""calib fit against scipy's differential_evolution on the same problems, in
one run: TS, PS, DA-TS and DA-PS, global and class-wise, over a threshold
grid, DE at scipy's defaults on both sides (popsize 15, tol 0.01, mutation
(0.5, 1), recombination 0.7, Latin hypercube, immediate updating, polish:
L-BFGS-B in scipy, calib's Ceres L-BFGS). It times scipy's fits alone (no
reading, no selection, no standardisation) and calib's whole processes
(`calib fit`, reading and hashing the file, writing the artefact), and
compares the objective values each reaches.

Usage: benchmarks/scipy_fit_compare.py CALIB_BINARY VAL.h5 [--thresholds A:B:S]
       [--calib-fraction F] [--runs R] [--configs TS:global,DA-PS:classwise,...]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np
from scipy.optimize import differential_evolution
from scipy.special import expit

parser = argparse.ArgumentParser()
parser.add_argument("calib")
parser.add_argument("data")
parser.add_argument("--thresholds", default="0.05:0.60:0.05")
parser.add_argument("--calib-fraction", type=float, default=0.4)
parser.add_argument("--runs", type=int, default=3, help="calib runs (median); scipy runs once")
parser.add_argument("--configs", default="TS:global,PS:global,DA-TS:global,DA-PS:global,"
                    "TS:classwise,PS:classwise,DA-TS:classwise,DA-PS:classwise")
parser.add_argument("--min-class-samples", type=int, default=50)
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


def standardise(q, c):
    """Per-class population statistics; the pooled ones where a class has
    fewer than 2 rows or no spread (calib's rule)."""
    z = np.zeros_like(q)
    for k in range(n_classes):
        m = c == k
        if m.sum() >= 2 and q[m].std() > 0:
            z[m] = (q[m] - q[m].mean()) / q[m].std()
        elif m.any():
            z[m] = (q[m] - q.mean()) / q.std()
    return z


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
    return time.perf_counter() - t0, r.fun, r.nfev


configs = [c.split(":") for c in args.configs.split(",")]
print(f"data {args.data}: calibration part {int(part.sum())} detections "
      f"({int((part & (expit(logit) >= grid[0])).sum())} at threshold {grid[0]}), "
      f"{len(grid)} thresholds {args.thresholds}")
print(f"{'configuration':<18} {'scipy fit s':>11} {'calib s':>9} {'ratio':>7} "
      f"{'max |dNLL|':>10} {'calib better':>12}")
total_scipy = total_calib = 0.0
worst = 0.0
for method, scope in configs:
    scipy_seconds, scipy_values = 0.0, {}
    for k, t in enumerate(grid):
        keep = part & (expit(logit) >= t)
        l, y, c = logit[keep], matched[keep], label[keep]
        z = standardise(density[keep], c)
        seconds, value, _ = scipy_fit(method, l, y, z, seed=k)
        scipy_seconds += seconds
        scipy_values[(k, -1)] = value
        if scope == "classwise":
            for cls in range(n_classes):
                m = c == cls
                if m.sum() < args.min_class_samples:
                    continue
                seconds, value, _ = scipy_fit(method, l[m], y[m], z[m], seed=k)
                scipy_seconds += seconds
                scipy_values[(k, cls)] = value
    calib_times = []
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/a.json"
        for _ in range(args.runs):
            t0 = time.perf_counter()
            subprocess.run([args.calib, "fit", "--data", args.data, "--task", "cls", "--method",
                            method, "--scope", scope, "--thresholds", args.thresholds,
                            "--calib-fraction", str(args.calib_fraction), "--out", out, "--quiet"]
                           + (["--gamma", str(gamma)] if method.startswith("DA-") else []), check=True)
            calib_times.append(time.perf_counter() - t0)
        artefact = json.load(open(out))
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
