#!/usr/bin/python3
"""calib fit against scipy's differential_evolution on the regression MCA
fit: DA-TS of the seven box variances, global, at one threshold, on the
true positives of a validation file's calibration part. Both sides minimise
the same MCA (DESIGN section 5: coverage at levels k / 100, trapezoid area,
in percent) of (s v + b) phi(s_sigma z), floored at 1e-12, with calib's
bounds (b scaled by the slice's median v) and DE at scipy's defaults without
polish (the MCA is piecewise constant; calib does not polish it either).
It times scipy's seven fits alone and calib's whole process, and compares
the MCA each reaches per output.

Usage: benchmarks/scipy_mca_compare.py CALIB_BINARY VAL.h5 [--threshold T] [--runs R]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np
from scipy.optimize import differential_evolution
from scipy.special import expit
from scipy.stats import norm

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_data  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("calib")
parser.add_argument("data")
parser.add_argument("--threshold", type=float, default=0.3)
parser.add_argument("--calib-fraction", type=float, default=0.4)
parser.add_argument("--runs", type=int, default=3)
args = parser.parse_args()
gamma = 0.3
outputs = ["x", "y", "z", "l", "w", "h", "yaw"]

with h5py.File(args.data, "r") as f:
    g = f["detections"]
    sample = g["sample"][:].astype(np.int64)
    label = g["label"][:].astype(np.int64)
    logit = g["logit"][:].astype(np.float64)
    matched = g["matched"][:].astype(bool)
    density = g["density"][:].astype(np.float64)
    mean = g["mean"][:].astype(np.float64)
    var = g["var"][:].astype(np.float64)
    gt = g["gt"][:].astype(np.float64)
    n_classes = len(f.attrs["class_names"])

distinct = np.unique(sample)
boundary = distinct[int(math.floor(args.calib_fraction * len(distinct)))]
selected = (sample < boundary) & (expit(logit) >= args.threshold)
# Density statistics from every selected detection, per class (pooled where a
# class has fewer than 2 or no spread); the fit uses the true positives.
z_all = compare_data.standardise(density[selected], label[selected], n_classes)
tp = matched[selected]
z = z_all[tp]
rows = np.flatnonzero(selected)[tp]

levels = np.arange(101) / 100.0
half = np.concatenate([[0.0], norm.ppf(0.5 + levels[1:100] / 2.0), [np.inf]])


def mca_objective(v, r, yaw):
    abs_r = np.abs(r)

    def mca(p):
        w = (p[0] * v + p[1]) * (1.0 + gamma * np.tanh(p[2] * z))
        w = np.where(w < 1e-12, 1e-12, w)
        s = abs_r * np.sqrt(w) if yaw else abs_r / np.sqrt(w)
        # Each residual's first level holding it (half[k] >= s), counted,
        # then accumulated: the coverage at every level in O(n log levels).
        first = np.searchsorted(half, s, side="left")
        coverage = np.cumsum(np.bincount(first, minlength=len(half))) / len(s)
        d = np.abs(coverage - levels)
        return 100.0 * float(np.sum(0.5 * 0.01 * (d[1:] + d[:-1])))

    return mca


scipy_seconds, scipy_values = 0.0, []
for k, name in enumerate(outputs):
    yaw = name == "yaw"
    v = var[rows, k]
    r = gt[rows, k] - mean[rows, k]
    if yaw:
        r = compare_data.wrap(r)
    v_med = np.partition(v, len(v) // 2)[len(v) // 2]  # calib's upper median
    bounds = [(0.01, 100.0), (0.0, 10.0 * v_med), (-10.0, 10.0)]
    t0 = time.perf_counter()
    res = differential_evolution(mca_objective(v, r, yaw), bounds, seed=k, polish=False)
    scipy_seconds += time.perf_counter() - t0
    scipy_values.append(res.fun)

calib_times = []
with tempfile.TemporaryDirectory() as tmp:
    out = f"{tmp}/a.json"
    for _ in range(args.runs):
        t0 = time.perf_counter()
        subprocess.run([args.calib, "fit", "--data", args.data, "--task", "reg", "--method", "DA-TS",
                        "--scope", "global", "--fitter", "de", "--thresholds", str(args.threshold), "--gamma",
                        str(gamma), "--calib-fraction", str(args.calib_fraction), "--out", out,
                        "--quiet"], check=True)
        calib_times.append(time.perf_counter() - t0)
    fit = json.load(open(out))["fits"][0]["fit"]
calib_values = [fit["outputs"][name] for name in outputs]
calib_seconds = statistics.median(calib_times)
print(f"regression DA-TS global MCA at threshold {args.threshold}: {len(rows)} true positives, 7 outputs")
print(f"  scipy differential_evolution (7 fits)  {scipy_seconds:8.2f} s")
print(f"  calib fit (whole command, median of {args.runs}) {calib_seconds:8.3f} s")
print(f"  ratio scipy / calib: {scipy_seconds / calib_seconds:.1f}x")
for name, a, b in zip(outputs, calib_values, scipy_values):
    print(f"  {name:>3}: MCA calib {a:.6f}  scipy {b:.6f}  difference {a - b:+.2e}")
