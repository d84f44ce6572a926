#!/usr/bin/python3
"""Independent Python reference for the calibration metrics of `calib`.

Written from /work/shared/DESIGN.md (sections 3, 4 and 5) only; it does not
read or share anything with the C++ implementation.  It is used by
make_golden.py to produce the golden fixtures under tests/golden/data/.

Conventions (DESIGN section 5):
  * everything in float64;
  * D-ECE, LaECE, LaACE and MCA (both variants) and KS in percent (x100);
  * NLL in nats per detection (mean), Brier as a mean (not percent);
  * a metric that cannot be computed is None (JSON null).

Interpretation choices made where DESIGN.md leaves room are marked "CHOICE"
below and listed in README.md.
"""

import math

import h5py
import numpy as np
from scipy.special import expit
from scipy.stats import kstest, norm
from shapely.geometry import LineString, Polygon
from shapely.ops import polygonize, unary_union

# ---------------------------------------------------------------------------
# constants
# ---------------------------------------------------------------------------
N_BINS = 25                 # D-ECE and LaECE bins
TAU = 2.0                   # LaECE localisation-quality cut-off (metres)
PROB_CLIP = 1e-6            # NLL / Brier probability clipping
MCA_LEVELS = np.arange(101, dtype=np.float64) / 100.0   # p_k = k / 100
TOOLBOX_LEVELS = np.linspace(0.0, 1.0, 100)              # uncertainty-toolbox

CLS_METRICS = ["dece", "laece", "laace", "nll", "brier"]
REG_METRICS = ["mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"]
METRICS = CLS_METRICS + REG_METRICS
OUTPUTS = ["x", "y", "z", "l", "w", "h", "yaw"]
YAW = 6

DEFAULT_THRESHOLDS = [round(0.05 * k, 10) for k in range(1, 13)]

NUSCENES_CLASSES = ["car", "truck", "construction_vehicle", "bus", "trailer",
                    "barrier", "motorcycle", "bicycle", "pedestrian",
                    "traffic_cone"]


# ---------------------------------------------------------------------------
# classification metrics
# ---------------------------------------------------------------------------
def bin_index(s, n_bins=N_BINS):
    """Bin index min(floor(s * B), B - 1), computed in float64."""
    s = np.asarray(s, dtype=np.float64)
    idx = np.floor(s * n_bins).astype(np.int64)
    return np.minimum(idx, n_bins - 1)


def localisation_quality(matched, center_dist, tau=TAU):
    """lq = 1 - min(d, tau) / tau for true positives, 0 for false positives."""
    matched = np.asarray(matched).astype(bool)
    d = np.asarray(center_dist, dtype=np.float64)
    lq = np.zeros(matched.shape, dtype=np.float64)
    lq[matched] = 1.0 - np.minimum(d[matched], tau) / tau
    return lq


def _binned_calibration_error(s, target, n_bins=N_BINS):
    """sum_b (|D_b| / n) |mean_b(s) - mean_b(target)|; empty bins weigh nothing."""
    s = np.asarray(s, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    n = s.size
    if n == 0:
        return None
    idx = bin_index(s, n_bins)
    total = 0.0
    for b in range(n_bins):
        m = idx == b
        cnt = int(m.sum())
        if cnt == 0:
            continue
        total += (cnt / n) * abs(float(np.mean(s[m])) - float(np.mean(target[m])))
    return total


def dece(s, y, n_bins=N_BINS):
    """Detection ECE in percent."""
    v = _binned_calibration_error(s, np.asarray(y, dtype=np.float64), n_bins)
    return None if v is None else 100.0 * v


def laece(s, y, center_dist, n_bins=N_BINS):
    """Localisation-aware ECE in percent."""
    v = _binned_calibration_error(s, localisation_quality(y, center_dist), n_bins)
    return None if v is None else 100.0 * v


def laace(s, y, center_dist):
    """Localisation-aware ACE: mean |s - lq| (no bins), percent."""
    s = np.asarray(s, dtype=np.float64)
    if s.size == 0:
        return None
    lq = localisation_quality(y, center_dist)
    return 100.0 * float(np.mean(np.abs(s - lq)))


def nll(s, y):
    """Binary NLL of s against y, nats per detection; s clipped to [1e-6, 1-1e-6]."""
    s = np.asarray(s, dtype=np.float64)
    if s.size == 0:
        return None
    y = np.asarray(y, dtype=np.float64)
    p = np.clip(s, PROB_CLIP, 1.0 - PROB_CLIP)
    return float(-np.mean(y * np.log(p) + (1.0 - y) * np.log(1.0 - p)))


def brier(s, y):
    """Brier score (mean squared error), s clipped to [1e-6, 1-1e-6]."""
    s = np.asarray(s, dtype=np.float64)
    if s.size == 0:
        return None
    y = np.asarray(y, dtype=np.float64)
    p = np.clip(s, PROB_CLIP, 1.0 - PROB_CLIP)
    return float(np.mean((p - y) ** 2))


def reliability(s, y, center_dist, n_bins=N_BINS):
    """Per-bin count, mean confidence, precision (mean y) and mean lq.

    Empty bins give None for the three means.
    """
    s = np.asarray(s, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    lq = localisation_quality(y, center_dist)
    idx = bin_index(s, n_bins)
    out = {"count": [], "mean_conf": [], "precision": [], "mean_lq": []}
    for b in range(n_bins):
        m = idx == b
        cnt = int(m.sum())
        out["count"].append(cnt)
        if cnt == 0:
            out["mean_conf"].append(None)
            out["precision"].append(None)
            out["mean_lq"].append(None)
        else:
            out["mean_conf"].append(float(np.mean(s[m])))
            out["precision"].append(float(np.mean(y[m])))
            out["mean_lq"].append(float(np.mean(lq[m])))
    return out


def classification_metrics(s, y, center_dist):
    return {
        "dece": dece(s, y),
        "laece": laece(s, y, center_dist),
        "laace": laace(s, y, center_dist),
        "nll": nll(s, y),
        "brier": brier(s, y),
    }


# ---------------------------------------------------------------------------
# regression metrics
# ---------------------------------------------------------------------------
def wrap_angle(a):
    """Wrap to [-pi, pi): (a + pi) mod 2 pi - pi, guarded against rounding."""
    a = np.asarray(a, dtype=np.float64)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w >= np.pi, w - 2.0 * np.pi, w)
    w = np.where(w < -np.pi, w + 2.0 * np.pi, w)
    return w


def standardised_residuals(gt, mu, var, kind="linear"):
    """r = (gt - mu) / sigma.

    kind "linear": sigma = sqrt(var).
    kind "yaw":    residual wrapped to [-pi, pi), var is kappa, sigma = sqrt(1/kappa).
    """
    gt = np.asarray(gt, dtype=np.float64)
    mu = np.asarray(mu, dtype=np.float64)
    var = np.asarray(var, dtype=np.float64)
    if kind == "yaw":
        resid = wrap_angle(gt - mu)
        sigma = np.sqrt(1.0 / var)
    elif kind == "linear":
        resid = gt - mu
        sigma = np.sqrt(var)
    else:
        raise ValueError(kind)
    return resid / sigma


def coverage(r):
    """c_k = fraction of rows with |r| <= Phi^-1(0.5 + p_k / 2), p_k = k/100, k=0..100."""
    r = np.asarray(r, dtype=np.float64)
    q = norm.ppf(0.5 + MCA_LEVELS / 2.0)       # q_0 = 0, q_100 = +inf
    inside = np.abs(r)[:, None] <= q[None, :]
    return inside.sum(axis=0) / r.size


def mca_from_residuals(r):
    """Miscalibration area (DESIGN default), percent: trapz of |c_k - p_k| over p."""
    r = np.asarray(r, dtype=np.float64)
    if r.size == 0:
        return None
    c = coverage(r)
    return 100.0 * float(np.trapz(np.abs(c - MCA_LEVELS), MCA_LEVELS))


def toolbox_coverage(r):
    """uncertainty-toolbox interval coverage on linspace(0, 1, 100)."""
    r = np.asarray(r, dtype=np.float64)
    lo = norm.ppf(0.5 - TOOLBOX_LEVELS / 2.0)
    hi = norm.ppf(0.5 + TOOLBOX_LEVELS / 2.0)
    inside = (r[:, None] >= lo[None, :]) & (r[:, None] <= hi[None, :])
    return inside.sum(axis=0) / r.size


def mca_toolbox_from_residuals(r):
    """uncertainty-toolbox miscalibration_area, percent.

    Polygon of (exp, obs) followed by reversed (exp, exp), closed; its
    boundary is noded with unary_union and polygonized, so that crossings of
    the diagonal split the region at the intersection; the areas are summed.
    """
    r = np.asarray(r, dtype=np.float64)
    if r.size == 0:
        return None
    exp = TOOLBOX_LEVELS
    obs = toolbox_coverage(r)
    pts = list(zip(exp, obs))
    pts += list(zip(reversed(exp), reversed(exp)))
    pts.append((exp[0], obs[0]))
    polygon = Polygon(pts)
    x, y = polygon.exterior.xy
    ls = LineString(np.c_[x, y])
    lr = LineString(ls.coords[:] + ls.coords[0:1])
    mls = unary_union(lr)
    area = float(np.asarray([p.area for p in polygonize(mls)]).sum())
    return 100.0 * area


def ks_from_residuals(rx, ry, rz):
    """KS statistic (percent) of M^2 = rx^2 + ry^2 + rz^2 against chi-square(3)."""
    rx = np.asarray(rx, dtype=np.float64)
    ry = np.asarray(ry, dtype=np.float64)
    rz = np.asarray(rz, dtype=np.float64)
    if rx.size == 0:
        return None
    m2 = rx ** 2 + ry ** 2 + rz ** 2
    return 100.0 * float(kstest(m2, "chi2", args=(3,)).statistic)


def regression_metrics(gt, mu, var, variant="standard"):
    """MCA_xyz, MCA_lwh, MCA_yaw and KS_xyz over the given true-positive rows.

    gt, mu, var: [n, 7]; var[:, 6] is kappa.  variant: "standard" (DESIGN
    default) or "toolbox" (uncertainty-toolbox miscalibration_area).
    """
    gt = np.asarray(gt, dtype=np.float64)
    if gt.shape[0] == 0:
        return {k: None for k in REG_METRICS}
    area = mca_from_residuals if variant == "standard" else mca_toolbox_from_residuals
    r = [standardised_residuals(gt[:, j], mu[:, j], var[:, j],
                                "yaw" if j == YAW else "linear") for j in range(7)]
    m = [area(rj) for rj in r]
    return {
        "mca_xyz": (m[0] + m[1] + m[2]) / 3.0,
        "mca_lwh": (m[3] + m[4] + m[5]) / 3.0,
        "mca_yaw": m[6],
        "ks_xyz": ks_from_residuals(r[0], r[1], r[2]),
    }


# ---------------------------------------------------------------------------
# file evaluation: split, thresholds, class-wise average, threshold mean
# ---------------------------------------------------------------------------
def _decode(v):
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)


def load(path):
    """Read a calib.detections file into float64 / int arrays."""
    with h5py.File(path, "r") as f:
        names = [_decode(v) for v in np.atleast_1d(f.attrs["class_names"])]
        g = f["detections"]
        d = {"class_names": names}
        d["sample"] = g["sample"][...].astype(np.int64)
        d["label"] = g["label"][...].astype(np.int64)
        d["logit"] = g["logit"][...].astype(np.float64)
        d["matched"] = g["matched"][...].astype(bool)
        d["center_dist"] = g["center_dist"][...].astype(np.float64)
        for k in ("mean", "var", "gt", "score_calibrated", "var_calibrated"):
            d[k] = g[k][...].astype(np.float64) if k in g else None
    return d


def part_mask(sample, part, calib_fraction):
    """Sequential split: first floor(f * S) distinct samples (ascending) = calib."""
    sample = np.asarray(sample)
    if part == "all":
        return np.ones(sample.shape, dtype=bool)
    uniq = np.unique(sample)                       # ascending, distinct
    k = math.floor(calib_fraction * len(uniq))     # float64 product, then floor
    in_calib = np.isin(sample, uniq[:k])
    if part == "calib":
        return in_calib
    if part == "test":
        return ~in_calib
    raise ValueError(part)


def _mean_or_none(values):
    """Equal-weight mean of the non-None values (sequential sum); None if none."""
    vals = [v for v in values if v is not None]
    if not vals:
        return None
    total = 0.0
    for v in vals:
        total += v
    return total / len(vals)


def evaluate(path, part="test", calib_fraction=0.4, thresholds=None,
             mca_variant="standard"):
    """Evaluate one detections file as `calib evaluate --json` would report it.

    Returns {"metrics": {...threshold-mean, class-averaged...},
             "per_threshold": [{"threshold", "n_detections", "n_true_positives",
                                "metrics"}],
             "per_class": {name: {"metrics", "per_threshold": [...]}}}.
    """
    if thresholds is None:
        thresholds = DEFAULT_THRESHOLDS
    d = load(path)
    names = d["class_names"]
    raw_score = expit(d["logit"])                     # thresholds select on this
    conf = d["score_calibrated"] if d["score_calibrated"] is not None else raw_score
    has_reg = d["mean"] is not None and d["var"] is not None and d["gt"] is not None
    var = None
    if has_reg:
        var = d["var_calibrated"] if d["var_calibrated"] is not None else d["var"]
    in_part = part_mask(d["sample"], part, calib_fraction)
    matched = d["matched"]
    label = d["label"]

    per_threshold = []
    per_class_thr = {n: [] for n in names}
    for t in thresholds:
        sel = in_part & (raw_score >= t)
        class_values = []
        for c, name in enumerate(names):
            rows = sel & (label == c)
            tp = rows & matched
            n_det, n_tp = int(rows.sum()), int(tp.sum())
            m = {k: None for k in METRICS}
            if n_det >= 1:
                m.update(classification_metrics(conf[rows], matched[rows],
                                                d["center_dist"][rows]))
            if has_reg and n_tp >= 1:
                m.update(regression_metrics(d["gt"][tp], d["mean"][tp], var[tp],
                                            mca_variant))
            class_values.append(m)
            per_class_thr[name].append({"threshold": t, "n_detections": n_det,
                                        "n_true_positives": n_tp, "metrics": m})
        avg = {k: _mean_or_none([m[k] for m in class_values]) for k in METRICS}
        per_threshold.append({"threshold": t, "n_detections": int(sel.sum()),
                              "n_true_positives": int((sel & matched).sum()),
                              "metrics": avg})

    headline = {k: _mean_or_none([e["metrics"][k] for e in per_threshold])
                for k in METRICS}
    per_class = {}
    for name in names:
        entries = per_class_thr[name]
        per_class[name] = {
            "metrics": {k: _mean_or_none([e["metrics"][k] for e in entries])
                        for k in METRICS},
            "per_threshold": entries,
        }
    return {"metrics": headline, "per_threshold": per_threshold,
            "per_class": per_class}


if __name__ == "__main__":
    import argparse
    import json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path")
    ap.add_argument("--part", default="test", choices=["calib", "test", "all"])
    ap.add_argument("--calib-fraction", type=float, default=0.4)
    ap.add_argument("--thresholds", default=None,
                    help="comma-separated list; default 0.05,...,0.60")
    ap.add_argument("--mca-variant", default="standard",
                    choices=["standard", "toolbox"])
    a = ap.parse_args()
    thr = None if a.thresholds is None else [float(x) for x in a.thresholds.split(",")]
    res = evaluate(a.path, a.part, a.calib_fraction, thr, a.mca_variant)
    print(json.dumps({"metrics": res["metrics"]}, indent=2, allow_nan=False))
