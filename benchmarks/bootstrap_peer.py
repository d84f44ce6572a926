#!/usr/bin/python3
"""The Python peer of calib's frame bootstrap, for timing beside it
(benchmarks/bootstrap_cost.sh): the nine calibration figures of every
threshold of the paper's grid, class-averaged, on resamples of a detections
file's frames, the way a numpy user would write it without re-evaluating
each resample: a resample is a weight per frame (numpy's generator), every
figure a weighted sum over the rows (np.bincount with weights), KS a
weighted cumulative sum over each class's M^2 sorted once. Per-row terms,
bins, coverage buckets and sort orders are computed once, outside the
timing. Prints the seconds a resample takes (median over the resamples).

Usage: benchmarks/bootstrap_peer.py FILE.h5 [--replicates R]
Needs Debian's python3-numpy, -scipy and -h5py (for comparison only).
"""
import argparse
import statistics
import time

import h5py
import numpy as np
from scipy.special import expit
from scipy.stats import chi2, norm

parser = argparse.ArgumentParser()
parser.add_argument("data")
parser.add_argument("--replicates", type=int, default=20)
args = parser.parse_args()

GRID = np.arange(1, 13) / 20.0
BINS, TAU, CLIP = 25, 2.0, 1e-6
LEVELS = np.arange(101) / 100.0
HALF = norm.ppf(0.5 + LEVELS / 2.0)
HALF[0], HALF[-1] = 0.0, np.inf

with h5py.File(args.data, "r") as f:
    g = f["detections"]
    sample = g["sample"][:]
    label = g["label"][:].astype(np.int64)
    s = expit(g["logit"][:].astype(np.float64))
    y = g["matched"][:].astype(np.float64)
    d = np.nan_to_num(g["center_dist"][:].astype(np.float64))
    mean, var, gt = (g[k][:].astype(np.float64) for k in ("mean", "var", "gt"))
classes = int(label.max()) + 1
frames, frame = np.unique(sample, return_inverse=True)

# Per-row terms, once.
lq = np.where(y == 1, 1.0 - np.minimum(d, TAU) / TAU, 0.0)
binned = np.minimum(np.floor(s * BINS).astype(np.int64), BINS - 1)
c = np.clip(s, CLIP, 1.0 - CLIP)
nll = -np.where(y == 1, np.log(c), np.log1p(-c))
brier = (c - y) ** 2
tp = y == 1
r = np.full((s.size, 7), np.nan)
r[tp, :6] = (gt[tp, :6] - mean[tp, :6]) / np.sqrt(var[tp, :6])
r[tp, 6] = (np.mod(gt[tp, 6] - mean[tp, 6] + np.pi, 2 * np.pi) - np.pi) * np.sqrt(var[tp, 6])
bucket = np.searchsorted(HALF, np.abs(np.nan_to_num(r)), side="left")
m2 = np.nansum(r[:, :3] ** 2, axis=1)
slices = []
for t in GRID:
    for k in range(classes):
        rows = np.flatnonzero((s >= t) & (label == k))
        tps = rows[tp[rows]]
        order = tps[np.argsort(m2[tps], kind="stable")]
        slices.append((rows, order, chi2.cdf(m2[order], 3)))


def figures(w_frame):
    """The class-averaged figures of every threshold under frame weights."""
    w = w_frame[frame]
    out = []
    for t_index in range(len(GRID)):
        per_class = []
        for k in range(classes):
            rows, order, cdf = slices[t_index * classes + k]
            wr = w[rows]
            n = wr.sum()
            values = [np.nan] * 9
            if n > 0:
                sy = np.bincount(binned[rows], wr * (s[rows] - y[rows]), BINS)
                sl = np.bincount(binned[rows], wr * (s[rows] - lq[rows]), BINS)
                values[:5] = [100 * np.abs(sy).sum() / n, 100 * np.abs(sl).sum() / n,
                              100 * (wr * np.abs(s[rows] - lq[rows])).sum() / n,
                              (wr * nll[rows]).sum() / n, (wr * brier[rows]).sum() / n]
            wt = w[order]
            ntp = wt.sum()
            if ntp > 0:
                mca = []
                for o in range(7):
                    cover = np.cumsum(np.bincount(bucket[order, o], wt, LEVELS.size)) / ntp
                    mca.append(100 * np.trapz(np.abs(cover - LEVELS), LEVELS))
                cum = np.cumsum(wt)
                ks = max(np.max(cum - ntp * cdf), np.max(ntp * cdf - (cum - wt)), 0.0) / ntp
                values[5:] = [np.mean(mca[:3]), np.mean(mca[3:6]), mca[6], 100 * ks]
            per_class.append(values)
        out.append(np.nanmean(np.array(per_class, dtype=np.float64), axis=0))
    return np.nanmean(np.array(out), axis=0)


rng = np.random.default_rng(0)
times = []
for _ in range(args.replicates):
    start = time.perf_counter()
    weights = np.bincount(rng.integers(0, frames.size, frames.size), minlength=frames.size).astype(np.float64)
    figures(weights)
    times.append(time.perf_counter() - start)
print(f"python peer (numpy {np.__version__}): {statistics.median(times) * 1000:.1f} ms a resample "
      f"(median of {args.replicates}; {s.size} detections, {frames.size} frames)")
