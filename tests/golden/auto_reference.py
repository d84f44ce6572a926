#!/usr/bin/python3
"""Independent optima for calib's auto fitter (tests/test_fit_auto.cpp).

1. Confidence NLL optima of DA-TS and DA-PS (gamma 0.2, calib's bounds) on
   small seeded slices whose NLL has several basins, one of them with a
   density gain saturated (phi(s z) a step in the sign of z): the optimum is
   the best of L-BFGS-B (scipy, analytic gradients) from 400 points of a
   Sobol sequence over the box, the identity and the naive optimum. Each
   case records the optimum, and what L-BFGS-B from the identity alone
   reaches, so the test knows the case is not one a single start solves.
2. The exact minimum of regression TS's MCA (DESIGN section 5: levels
   k / 100, trapezoid, percent) over T in [0.01, 100] on seeded slices, by
   brute force: the MCA of v / T is constant between consecutive
   breakpoints T = h_k^2 v_i / r_i^2 (T = r_i^2 kappa_i / h_k^2 for a
   concentration), so its minimum is the least of its values at the
   geometric midpoints of all of them (and the bounds).

  /usr/bin/python3 tests/golden/auto_reference.py --out tests/golden/data/auto_optima.json
"""
import argparse
import json

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit, log_expit
from scipy.stats import norm, qmc

GAMMA = 0.2
BOUNDS = {"DA-TS": [(0.05, 20.0), (-10.0, 10.0)],
          "DA-PS": [(0.01, 10.0), (-10.0, 10.0), (-10.0, 10.0), (-10.0, 10.0)]}
IDENTITY = {"DA-TS": [1.0, 0.0], "DA-PS": [1.0, 0.0, 0.0, 0.0]}


def phi(x):
    return 1.0 + GAMMA * np.tanh(x)


def dphi(x):
    return GAMMA * (1.0 - np.tanh(x) ** 2)


def logit_and_gradient(method, p, l, z):
    if method == "DA-TS":
        f = phi(p[1] * z)
        m = l / (p[0] * f)
        return m, np.stack([-l / (p[0] ** 2 * f), -l / (p[0] * f * f) * dphi(p[1] * z) * z])
    m = p[0] * l * phi(p[2] * z) + p[1] * phi(p[3] * z)
    return m, np.stack([l * phi(p[2] * z), phi(p[3] * z), p[0] * l * dphi(p[2] * z) * z,
                        p[1] * dphi(p[3] * z) * z])


def nll(method, l, y, z):
    def f(p):
        m, dm = logit_and_gradient(method, p, l, z)
        loss = -(y * log_expit(m) + (1.0 - y) * log_expit(-m))
        return loss.mean(), dm @ (expit(m) - y) / len(y)
    return f


def lbfgsb(f, x0, bounds):
    r = minimize(f, np.array(x0, float), jac=True, method="L-BFGS-B", bounds=bounds,
                 options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 20000})
    return float(r.fun), [float(v) for v in r.x]


def confidence_case(method, n, seed, truth):
    rng = np.random.default_rng(seed)
    l = rng.normal(0.3, 2.0, n)
    z = rng.normal(0.0, 1.0, n)
    m_true, _ = logit_and_gradient(method, truth, l, z)
    y = (rng.uniform(size=n) < expit(m_true)).astype(float)
    f = nll(method, l, y, z)
    bounds = BOUNDS[method]
    identity = lbfgsb(f, IDENTITY[method], bounds)
    # The naive optimum: the gains held at 0, then freed.
    gains = [1] if method == "DA-TS" else [2, 3]
    free = [j for j in range(len(bounds)) if j not in gains]

    def held(q):
        p = np.array(IDENTITY[method], float)
        p[free] = q
        v, g = f(p)
        return v, g[free]
    _, q = lbfgsb(held, [IDENTITY[method][j] for j in free], [bounds[j] for j in free])
    start = np.array(IDENTITY[method], float)
    start[free] = q
    naive = lbfgsb(f, start, bounds)
    best = min(identity, naive)
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    for u in qmc.Sobol(len(bounds), scramble=False).random(512)[1:401]:
        best = min(best, lbfgsb(f, lo + (hi - lo) * u, bounds))
    return {"method": method, "n": n, "seed": seed, "gamma": GAMMA, "truth": truth,
            "logit": l.tolist(), "z": z.tolist(), "y": y.tolist(),
            "optimum": {"nll": best[0], "params": best[1]},
            "identity_lbfgsb": identity[0], "naive_lbfgsb": naive[0]}


LEVELS = np.arange(101) / 100.0
HALF = np.concatenate([[0.0], norm.ppf(0.5 + LEVELS[1:100] / 2.0), [np.inf]])


def mca(s):
    # coverage at level k: the fraction with |r| / sigma <= h_k
    cov = np.array([(s <= h).mean() for h in HALF])
    d = np.abs(cov - LEVELS)
    return 100.0 * float(np.sum(0.5 * 0.01 * (d[1:] + d[:-1])))


def scale_case(n, seed, yaw):
    rng = np.random.default_rng(seed)
    v = 0.05 * np.exp(rng.normal(0.0, 0.5, n))
    if yaw:  # a concentration kappa = 1 / sigma^2; residuals of variance 1.7 / kappa
        kappa = 1.0 / v
        r = rng.standard_t(5, n) * np.sqrt(1.7 / kappa) * 0.8
        q = r * r * kappa      # squared standardised residual at T = 1; it scales as 1 / T
        base = kappa
    else:  # heavy-tailed residuals of variance about 0.6 v
        r = rng.standard_t(4, n) * np.sqrt(0.6 * v) * 0.7
        q = r * r / v          # scales as T
        base = v
    h2 = HALF[1:100] ** 2
    breaks = (q[:, None] / h2[None, :]) if yaw else (h2[None, :] / q[:, None])
    t = np.sort(np.concatenate([breaks.ravel(), [0.01, 100.0]]))
    t = t[(t >= 0.01) & (t <= 100.0)]
    candidates = np.concatenate([[0.01, 100.0], np.sqrt(t[1:] * t[:-1])])
    best_value, best_t = np.inf, 1.0
    for T in candidates:
        s = np.abs(r) * np.sqrt(base / T) if yaw else np.abs(r) / np.sqrt(base / T)
        value = mca(s)
        if value < best_value:
            best_value, best_t = value, float(T)
    return {"n": n, "seed": seed, "yaw": yaw, "v": base.tolist(), "residual": r.tolist(),
            "optimum": {"mca": best_value, "T": best_t}}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    cases = []
    # Seeds chosen (searched once, in order) so that L-BFGS-B from the
    # identity ends above the optimum: slices with more than one basin.
    for method, n, truth in [("DA-TS", 200, [1.3, 6.0]), ("DA-PS", 250, [0.7, -0.3, -6.0, 4.0])]:
        for seed in range(1, 200):
            c = confidence_case(method, n, seed, truth)
            if c["identity_lbfgsb"] > c["optimum"]["nll"] * (1 + 1e-6):
                cases.append(c)
                break
    scale = [scale_case(400, 3, False), scale_case(300, 4, True)]
    with open(args.out, "w") as f:
        json.dump({"confidence": cases, "scale": scale}, f)


if __name__ == "__main__":
    main()
