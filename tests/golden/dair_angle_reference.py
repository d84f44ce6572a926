#!/usr/bin/python3
"""The DA-IR objective over the angle of (w_s, w_d), independently of calib.

    /usr/bin/python3 tests/golden/dair_angle_reference.py

Writes data/dair_angle.json: a small slice (logit, z, y) and, from
scikit-learn's IsotonicRegression(out_of_bounds="clip", y_min=0, y_max=1)
with the clipped NLL (DESIGN.md sections 6 and 7), the objective

    g(theta) = mean_i clipped_nll(iso_theta(u_i), y_i),
    u = cos(theta) p + sin(theta) z,  p = expit(logit),

at a few angles and parameter points, and its minimum over theta in
[-pi/2, pi/2] (the directions of w_s in [0, 1], w_d in [-1, 1]), and over
the narrower arc of a user box that excludes the best direction.

g is piecewise constant in theta: the isotonic fit depends on u only through
the order of the rows (and their ties), and the order of rows i and j changes
only where cos(theta) (p_i - p_j) + sin(theta) (z_i - z_j) = 0. The script
evaluates g at the middle of every interval between consecutive such angles
(and at each angle itself), so its minimum is g's exact minimum over the
range, not a grid's approximation. A fine uniform grid (20001 angles) is
evaluated too, as the check the brief asks for; its minimum can only be
above or equal to the exact one.

Also: the objective at w = (w_s, w_d, b) for a few points, and after a
positive rescaling and shift of the feature (the invariance the angle search
rests on), and the constant map's objective (w_s = w_d = 0).

Written from DESIGN.md without looking at the C++ code; deterministic.
"""

import json
import math
import os

import numpy as np
from scipy.special import expit
from sklearn.isotonic import IsotonicRegression

HERE = os.path.dirname(os.path.abspath(__file__))
CLIP = 1e-6
N = 240


def clipped_nll(s, y):
    c = np.clip(s, CLIP, 1.0 - CLIP)
    return float(np.mean(np.where(y > 0.5, -np.log(c), -np.log1p(-c))))


def objective_of_feature(u, y):
    iso = IsotonicRegression(out_of_bounds="clip", y_min=0.0, y_max=1.0, increasing=True)
    iso.fit(u, y)
    return clipped_nll(iso.predict(u), y)


def objective_at(w, p, z, y):
    return objective_of_feature(w[0] * p + w[1] * z + w[2], y)


def main():
    rng = np.random.default_rng(20261216)
    logit = rng.normal(0.0, 1.5, N)
    z = rng.normal(0.0, 1.0, N)
    # Outcomes depend on the density as well as the logit: the best direction
    # leans towards +z.
    y = (rng.uniform(size=N) < expit(logit + 0.8 * z)).astype(float)
    p = expit(logit)

    # Angles where two rows swap order, within [-pi/2, pi/2].
    dp = p[:, None] - p[None, :]
    dz = z[:, None] - z[None, :]
    iu = np.triu_indices(N, 1)
    swaps = np.arctan2(-dp[iu], dz[iu])  # cos t dp + sin t dz = 0 <=> tan t = -dp / dz
    swaps = np.concatenate([swaps, swaps + math.pi, swaps - math.pi])
    lo, hi = -math.pi / 2, math.pi / 2
    swaps = np.unique(swaps[(swaps > lo) & (swaps < hi)])
    edges = np.concatenate([[lo], swaps, [hi]])
    candidates = np.concatenate([edges, 0.5 * (edges[:-1] + edges[1:])])

    def g(t):
        return objective_at((math.cos(t), math.sin(t), 0.0), p, z, y)

    values = np.array([g(t) for t in candidates])
    best = int(np.argmin(values))
    exact_min = float(values[best])
    # The interval of angles around the best candidate that reach the minimum.
    order = np.argsort(candidates)
    sorted_t, sorted_v = candidates[order], values[order]
    k = int(np.where(order == best)[0][0])
    a = k
    while a > 0 and sorted_v[a - 1] <= exact_min + 1e-15:
        a -= 1
    b = k
    while b + 1 < len(sorted_t) and sorted_v[b + 1] <= exact_min + 1e-15:
        b += 1

    grid = np.linspace(lo, hi, 20001)
    grid_values = np.array([g(t) for t in grid])
    grid_min = float(grid_values.min())
    assert grid_min >= exact_min - 1e-15, (grid_min, exact_min)

    probes = [0.0, 0.3, -1.2, 1.0, 0.5 * (sorted_t[a] + sorted_t[b])]
    points = [[1.0, 0.0, 0.0], [0.7, 0.4, -0.3], [0.2, -0.9, 0.5], [0.05, 1.0, 0.0]]
    invariance = []
    for w in points:
        base = objective_at(w, p, z, y)
        scaled = objective_at([2.5 * w[0], 2.5 * w[1], 2.5 * w[2] + 0.7], p, z, y)
        assert abs(base - scaled) < 1e-12, (w, base, scaled)
        invariance.append({"params": w, "objective": base})

    # A user box that excludes the best direction: w_s in [0.5, 1],
    # w_d in [-1, -0.2] holds the angles between its extreme corners.
    box = {"w_s": [0.5, 1.0], "w_d": [-1.0, -0.2], "b": [-1.0, 1.0]}
    arc = [math.atan2(-1.0, 0.5), math.atan2(-0.2, 1.0)]
    inside = [t for t in candidates if arc[0] <= t <= arc[1]] + arc
    restricted_min = min(g(t) for t in inside)

    out = {
        "generator": "tests/golden/dair_angle_reference.py (scikit-learn %s)"
                     % __import__("sklearn").__version__,
        "clip": CLIP,
        "logit": logit.tolist(),
        "z": z.tolist(),
        "y": y.tolist(),
        "theta_range": [lo, hi],
        "intervals_evaluated": int(len(candidates)),
        "exact_min": exact_min,
        "argmin_interval": [float(sorted_t[a]), float(sorted_t[b])],
        "grid_points": int(len(grid)),
        "grid_min": grid_min,
        "probes": [{"theta": float(t), "objective": g(t)} for t in probes],
        "points": invariance,
        "restricted": {"bounds": box, "theta_range": arc, "exact_min": restricted_min},
        "constant_map": objective_at([0.0, 0.0, 0.0], p, z, y),
        "ir": g(0.0),
    }
    path = os.path.join(HERE, "data", "dair_angle.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("%s: exact min %.17g on theta in [%.6f, %.6f] (%d intervals); grid min %.17g; IR %.6f; "
          "constant %.6f" % (path, exact_min, sorted_t[a], sorted_t[b], len(candidates), grid_min,
                              out["ir"], out["constant_map"]))


if __name__ == "__main__":
    main()
