#!/usr/bin/python3
"""A numpy reference of calib's frame bootstrap (DESIGN.md sections 4, 5, 14).

Written from DESIGN.md alone: it shares no code with calib's C++ (nor with
tests/golden/reference.py). A resample is taken literally: the rows of every
drawn frame, copied as often as the frame is drawn, form a new detections
table, and the section 5 metrics are computed on it from their definitions
(per class, class-averaged over the classes present, threshold mean over
the thresholds where the class average exists). calib instead sums per-frame
statistics with weights; the two must agree to 1e-12.

Conventions: D-ECE, LaECE, LaACE, MCA and KS in percent; NLL in nats per
detection; Brier a mean. None (JSON null) where a figure is undefined.
"""

import math

import numpy as np
from scipy.special import expit
from scipy.stats import chi2, norm

METRICS = ["dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"]
N_CLS = 5
BINS = 25
TAU = 2.0
CLIP = 1e-6


def levels_of(variant):
    """Nominal coverage levels and interval half-widths Phi^-1(0.5 + p / 2)."""
    if variant == "design":
        p = np.arange(101, dtype=np.float64) / 100.0
    else:  # uncertainty-toolbox: linspace(0, 1, 100)
        p = np.linspace(0.0, 1.0, 100)
    q = norm.ppf(0.5 + p / 2.0)
    q[0] = 0.0
    q[-1] = np.inf
    return p, q


def wrap(a):
    """Angle wrapped to [-pi, pi)."""
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w >= np.pi, w - 2.0 * np.pi, w)
    return np.where(w < -np.pi, -np.pi, w)


def residuals(mean, var, gt):
    """Standardised residuals of the seven outputs: (gt - mu) / sigma, yaw
    wrapped and scaled by sqrt(kappa)."""
    r = (gt[:, :6] - mean[:, :6]) / np.sqrt(var[:, :6])
    yaw = wrap(gt[:, 6] - mean[:, 6]) * np.sqrt(var[:, 6])
    return np.column_stack([r, yaw])


def classification(s, y, d):
    """D-ECE, LaECE, LaACE (percent), NLL, Brier of one class's rows."""
    n = s.size
    lq = np.where(y == 1, 1.0 - np.minimum(np.where(y == 1, d, 0.0), TAU) / TAU, 0.0)
    b = np.minimum(np.floor(s * BINS).astype(np.int64), BINS - 1)
    dece = laece = 0.0
    for k in range(BINS):
        m = b == k
        c = int(m.sum())
        if c == 0:
            continue
        dece += c / n * abs(s[m].mean() - y[m].mean())
        laece += c / n * abs(s[m].mean() - lq[m].mean())
    laace = np.abs(s - lq).mean()
    c = np.clip(s, CLIP, 1.0 - CLIP)
    nll = -np.mean(np.where(y == 1, np.log(c), np.log1p(-c)))
    brier = np.mean((c - y) ** 2)
    return [100.0 * dece, 100.0 * laece, 100.0 * laace, nll, brier]


def area(p, coverage, variant):
    """Miscalibration area: trapezoid of |c - p|, or (toolbox) the exact area
    between the piecewise-linear curve and the diagonal."""
    dev = coverage - p
    if variant == "design":
        return np.trapz(np.abs(dev), p)
    total = 0.0
    for k in range(len(p) - 1):
        h = p[k + 1] - p[k]
        d0, d1 = dev[k], dev[k + 1]
        if d0 * d1 >= 0.0:
            total += 0.5 * h * (abs(d0) + abs(d1))
        else:  # crossing the diagonal: two triangles meeting there
            total += 0.5 * h * (d0 * d0 + d1 * d1) / (abs(d0) + abs(d1))
    return total


def regression(r, variant):
    """MCA_xyz, MCA_lwh, MCA_yaw, KS_xyz (percent) of one class's true
    positives' residuals r [n, 7]."""
    p, q = levels_of(variant)
    mca = []
    for k in range(7):
        a = np.abs(r[:, k])
        coverage = (a[None, :] <= q[:, None]).mean(axis=1)
        mca.append(100.0 * area(p, coverage, variant))
    m2 = np.sort(r[:, 0] ** 2 + r[:, 1] ** 2 + r[:, 2] ** 2)
    n = m2.size
    f = chi2.cdf(m2, 3)
    i = np.arange(1, n + 1)
    ks = max(np.max(i / n - f), np.max(f - (i - 1) / n), 0.0)
    return [np.mean(mca[0:3]), np.mean(mca[3:6]), mca[6], 100.0 * ks]


def evaluate(t, thresholds, variant, num_classes):
    """Per-threshold class-averaged figures [T][9] and the threshold means
    [9] of a table t (dict of arrays: select, label, s, y, d, r or None)."""
    per_threshold = []
    for th in thresholds:
        sel = t["select"] >= th
        per_class = []
        for c in range(num_classes):
            m = sel & (t["label"] == c)
            values = [None] * 9
            if m.any():
                values[:N_CLS] = classification(t["s"][m], t["y"][m], t["d"][m])
            tp = m & (t["y"] == 1)
            if t["r"] is not None and tp.any():
                values[N_CLS:] = regression(t["r"][tp], variant)
            per_class.append(values)
        row = []
        for k in range(9):
            present = [v[k] for v in per_class if v[k] is not None]
            row.append(float(np.mean(present)) if present else None)
        per_threshold.append(row)
    headline = []
    for k in range(9):
        present = [row[k] for row in per_threshold if row[k] is not None]
        headline.append(float(np.mean(present)) if present else None)
    return per_threshold, headline


def resample(t, frame_of_row, draws):
    """The rows of the drawn frames, each frame's rows as often as drawn."""
    rows_of = {}
    for j, f in enumerate(frame_of_row):
        rows_of.setdefault(int(f), []).append(j)
    order = np.concatenate([np.asarray(rows_of[int(f)], dtype=np.int64) for f in draws])
    return {k: (None if v is None else v[order]) for k, v in t.items()}


def quantile(values, q):
    """numpy's default (linear) quantile, the rule calib documents."""
    return float(np.quantile(np.asarray(values, dtype=np.float64), q))


def interval(values, confidence):
    """The percentile interval; None when a value is undefined."""
    if any(v is None or (isinstance(v, float) and math.isnan(v)) for v in values):
        return None
    return [quantile(values, (1.0 - confidence) / 2.0), quantile(values, (1.0 + confidence) / 2.0)]


def table(h5, rows, score=None, var=None, z=None):
    """The columns the metrics read, for `rows` of an open h5py file.
    score: the confidences measured (default sigmoid(logit)); var: the
    variances measured (default the file's)."""
    g = h5["detections"]
    logit = g["logit"][:][rows].astype(np.float64)
    t = {
        "select": expit(logit),
        "label": g["label"][:][rows].astype(np.int64),
        "y": g["matched"][:][rows].astype(np.int64),
        "d": g["center_dist"][:][rows].astype(np.float64),
    }
    t["s"] = t["select"] if score is None else score
    if "mean" in g and "var" in g and "gt" in g:
        v = g["var"][:][rows].astype(np.float64) if var is None else var
        r = np.full((len(rows), 7), np.nan)
        tp = t["y"] == 1
        r[tp] = residuals(g["mean"][:][rows][tp].astype(np.float64), v[tp],
                          g["gt"][:][rows][tp].astype(np.float64))
        t["r"] = r
    else:
        t["r"] = None
    return t
