#!/usr/bin/python3
"""Times scipy's differential_evolution against `calib fit` on the same
problem: the global DA-TS (or TS, DA-PS) NLL of a validation file's
calibration part at one threshold, with scipy's default settings on both
sides, and compares the optima they reach.

Usage: benchmarks/scipy_de_compare.py CALIB_BINARY VAL.h5 [METHOD] [THRESHOLD] [RUNS]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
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

calib, path = sys.argv[1], sys.argv[2]
method = sys.argv[3] if len(sys.argv) > 3 else "DA-TS"
threshold = float(sys.argv[4]) if len(sys.argv) > 4 else 0.3
runs = int(sys.argv[5]) if len(sys.argv) > 5 else 3
gamma = 0.2

with h5py.File(path, "r") as f:
    g = f["detections"]
    sample = g["sample"][:].astype(np.int64)
    label = g["label"][:].astype(np.int64)
    logit = g["logit"][:].astype(np.float64)
    matched = g["matched"][:].astype(np.float64)
    density = g["density"][:].astype(np.float64)
    n_classes = len(f.attrs["class_names"])

# The calibration part (DESIGN section 4) and the threshold.
distinct = np.unique(sample)
boundary = distinct[int(math.floor(0.4 * len(distinct)))]
keep = (sample < boundary) & (expit(logit) >= threshold)
l, y, q, c = logit[keep], matched[keep], density[keep], label[keep]
# Per-class standardisation with population statistics.
z = np.zeros_like(q)
for k in range(n_classes):
    m = c == k
    if m.sum() >= 2 and q[m].std() > 0:
        z[m] = (q[m] - q[m].mean()) / q[m].std()
    elif m.any():
        z[m] = (q[m] - q.mean()) / q.std()

def phi(x):
    return 1.0 + gamma * np.tanh(x)

maps = {
    "TS": (lambda p: l / p[0], [(0.05, 20.0)]),
    "DA-TS": (lambda p: l / (p[0] * phi(p[1] * z)), [(0.05, 20.0), (-10.0, 10.0)]),
    "DA-PS": (lambda p: p[0] * l * phi(p[2] * z) + p[1] * phi(p[3] * z),
              [(0.01, 10.0), (-10.0, 10.0), (-10.0, 10.0), (-10.0, 10.0)]),
}
mapping, bounds = maps[method]

def nll(p):
    m = mapping(p)
    return float(np.mean(np.logaddexp(0.0, m) - y * m))

scipy_times, scipy_values = [], []
for seed in range(runs):
    t0 = time.perf_counter()
    r = differential_evolution(nll, bounds, seed=seed)
    scipy_times.append(time.perf_counter() - t0)
    scipy_values.append(r.fun)

calib_times, calib_values = [], []
with tempfile.TemporaryDirectory() as tmp:
    for seed in range(runs):
        out = f"{tmp}/a.json"
        t0 = time.perf_counter()
        subprocess.run([calib, "fit", "--data", path, "--task", "cls", "--method", method,
                        "--scope", "global", "--thresholds", str(threshold), "--seed", str(seed),
                        "--out", out, "--quiet"], check=True)
        calib_times.append(time.perf_counter() - t0)
        calib_values.append(json.load(open(out))["fits"][0]["fit"]["objective_value"])

print(f"{method} global NLL at threshold {threshold}: {keep.sum()} calibration detections, {runs} runs")
print(f"  scipy differential_evolution  median {statistics.median(scipy_times):7.2f} s  best NLL {min(scipy_values):.12f}")
print(f"  calib fit (whole command)     median {statistics.median(calib_times):7.2f} s  best NLL {min(calib_values):.12f}")
print(f"  ratio scipy / calib: {statistics.median(scipy_times) / statistics.median(calib_times):.1f}x;"
      f" NLL difference {min(calib_values) - min(scipy_values):+.2e}")
