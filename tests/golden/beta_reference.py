#!/usr/bin/python3
"""Independent reference for Beta calibration (DESIGN section 6).

Fits Beta calibration, sigmoid(a ln p - b ln(1 - p) + c) with
p = sigmoid(logit) clipped to [1e-6, 1 - 1e-6] and bounds a, b in [0, 20],
c in [-20, 20], by scipy on the same NLL as calib (the exact log-loss of the
calibrated logit), global and class-wise (classes with fewer than 50
calibration detections use the global set), on the calibration part of a
detections file at every threshold of the grid, and reports the class-averaged
D-ECE and LaECE on its test part, the threshold mean (reference.py's metrics).

The NLL is convex in (a, b, c) (a logistic regression on ln p, -ln(1 - p)
and 1), so L-BFGS-B from the identity finds the optimum that calib's routes
find; the comparison tolerance is the optimisers' (docs/adding-a-calibrator.md).

  /usr/bin/python3 tests/golden/beta_reference.py FILE.h5 [--thresholds 0.1,0.3] [--out JSON]

The fixture golden/data/beta_reference.json (tests/test_beta.cpp) is
  calib synth --out D --samples 400 --no-shift --seed 11
  /usr/bin/python3 tests/golden/beta_reference.py D/val.h5 --thresholds 0.1,0.3,0.5 \
      --out tests/golden/data/beta_reference.json
"""
import argparse
import json
import math
import os
import sys

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, log_expit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reference  # noqa: E402

CLIP = 1e-6
BOUNDS = [(0.0, 20.0), (0.0, 20.0), (-20.0, 20.0)]
MIN_CLASS_SAMPLES = 50
GRID = [round(0.05 * k, 12) for k in range(1, 13)]


def features(logit):
    p = np.clip(expit(logit), CLIP, 1.0 - CLIP)
    return np.stack([np.log(p), -np.log1p(-p), np.ones_like(p)], axis=1)


def fit_beta(logit, y):
    x = features(logit)

    def nll(theta):
        m = x @ theta
        # -log sigmoid(m) for positives, -log(1 - sigmoid(m)) for negatives.
        loss = -(y * log_expit(m) + (1.0 - y) * log_expit(-m))
        grad = x.T @ (expit(m) - y)
        return loss.mean(), grad / len(y)

    best = None
    for start in ([1.0, 1.0, 0.0], [0.5, 0.5, 0.0], [2.0, 2.0, 0.0]):
        r = minimize(nll, np.array(start), jac=True, method="L-BFGS-B", bounds=BOUNDS,
                     options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10000})
        if best is None or r.fun < best.fun:
            best = r
    return best.x, float(best.fun)


def calibrate(theta, logit):
    return expit(features(logit) @ theta)


def class_average(values):
    vals = [v for v in values if v is not None]
    return sum(vals) / len(vals) if vals else None


def run(path, calib_fraction=0.4, grid=GRID):
    d = reference.load(path)
    names = d["class_names"]
    score = expit(d["logit"])
    calib = reference.part_mask(d["sample"], "calib", calib_fraction)
    test = reference.part_mask(d["sample"], "test", calib_fraction)
    y = d["matched"].astype(np.float64)
    out = {}
    for scope in ("global", "classwise"):
        per_threshold = []
        for t in grid:
            fit_rows = calib & (score >= t)
            theta_global, nll_global = fit_beta(d["logit"][fit_rows], y[fit_rows])
            thetas = []
            for c in range(len(names)):
                rows = fit_rows & (d["label"] == c)
                if scope == "classwise" and rows.sum() >= MIN_CLASS_SAMPLES:
                    thetas.append(fit_beta(d["logit"][rows], y[rows])[0])
                else:
                    thetas.append(theta_global)
            dece, laece = [], []
            for c in range(len(names)):
                rows = test & (score >= t) & (d["label"] == c)
                if rows.sum() == 0:
                    dece.append(None)
                    laece.append(None)
                    continue
                s = calibrate(thetas[c], d["logit"][rows])
                dece.append(reference.dece(s, d["matched"][rows]))
                laece.append(reference.laece(s, d["matched"][rows], d["center_dist"][rows]))
            per_threshold.append({"threshold": t, "global_params": list(theta_global),
                                  "global_nll": nll_global,
                                  "dece": class_average(dece), "laece": class_average(laece)})
        out[scope] = {
            "dece": sum(e["dece"] for e in per_threshold) / len(per_threshold),
            "laece": sum(e["laece"] for e in per_threshold) / len(per_threshold),
            "per_threshold": per_threshold,
        }
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path")
    ap.add_argument("--calib-fraction", type=float, default=0.4)
    ap.add_argument("--thresholds", help="comma-separated grid; default 0.05,...,0.60")
    ap.add_argument("--out")
    a = ap.parse_args()
    grid = GRID if a.thresholds is None else [float(x) for x in a.thresholds.split(",")]
    res = run(a.path, a.calib_fraction, grid)
    text = json.dumps(res, indent=1, allow_nan=False)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(json.dumps({s: {"dece": res[s]["dece"], "laece": res[s]["laece"]} for s in res}, indent=1))
