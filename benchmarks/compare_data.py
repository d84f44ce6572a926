"""What the scipy comparisons (benchmarks/*_compare.py) share: reading a
detections file, calib's sequential split and per-class density
standardisation (DESIGN section 4), the threshold grid, the yaw wrap and the
design MCA (DESIGN section 5), written once in numpy for every side-by-side
script. Needs Debian's python3-numpy, -scipy and -h5py."""
import math

import h5py
import numpy as np
from scipy.stats import norm


def read(path, fields):
    """The /detections datasets `fields` as float64 (sample, label int64;
    matched bool), and the number of classes."""
    with h5py.File(path, "r") as f:
        g = f["detections"]
        out = {}
        for name in fields:
            a = g[name][:]
            out[name] = (a.astype(np.int64) if name in ("sample", "label")
                         else a.astype(bool) if name == "matched" else a.astype(np.float64))
        return out, len(f.attrs["class_names"])


def calibration_part(sample, fraction):
    """The first floor(fraction * S) of the S distinct samples (calib's split)."""
    distinct = np.unique(sample)
    return sample < distinct[int(math.floor(fraction * len(distinct)))]


def grid(text):
    """A threshold range "a:b:s" as calib reads it."""
    lo, hi, step = (float(v) for v in text.split(":"))
    return [round(lo + k * step, 10) for k in range(int(round((hi - lo) / step)) + 1)]


def standardise(q, c, n_classes):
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


def wrap(a):
    """A yaw residual wrapped to [-pi, pi)."""
    w = a - 2 * np.pi * np.floor((a + np.pi) / (2 * np.pi))
    w = np.where(w >= np.pi, w - 2 * np.pi, w)
    return np.where(w < -np.pi, -np.pi, w)


LEVELS = np.arange(101) / 100.0
HALF = np.concatenate([[0.0], norm.ppf(0.5 + LEVELS[1:100] / 2.0), [np.inf]])


def mca(standardised):
    """The design MCA in percent of |standardised residuals|: each residual's
    first level holding it, counted, accumulated into the coverage."""
    first = np.searchsorted(HALF, standardised, side="left")
    coverage = np.cumsum(np.bincount(first, minlength=len(HALF)))[:len(HALF)] / len(standardised)
    d = np.abs(coverage - LEVELS)
    return 100.0 * float(np.sum(0.5 * 0.01 * (d[1:] + d[:-1])))
