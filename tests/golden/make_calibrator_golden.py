#!/usr/bin/python3
"""Regenerate the calibrator golden fixtures in tests/golden/data/.

    /usr/bin/python3 tests/golden/make_calibrator_golden.py

Writes
    data/isotonic_cases.json      IR and DA-IR predictions (scikit-learn)
    data/parametric_optima.json   NLL optima of TS, PS, DA-TS, DA-PS (scipy)

Written from DESIGN.md section 6 only, without looking at the C++ code.
Deterministic: every random draw comes from numpy Generators with fixed seeds.

Conventions (DESIGN.md section 6):
    p = sigmoid(l), phi(x) = 1 + gamma * tanh(x), gamma = 0.2
    TS     m = l / T
    PS     m = a l + b
    DA-TS  m = l / (T phi(s_T z))
    DA-PS  m = a l phi(s_a z) + b phi(s_b z)
    NLL    mean(softplus(m) - y m), exact (no clipping)
    IR     IsotonicRegression(out_of_bounds="clip", y_min=0, y_max=1,
                              increasing=True) fitted on (p, y)
    DA-IR  the same isotonic regression of y on u = w_s p + w_d z + b
"""

import json
import math
import os

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit
from sklearn.isotonic import IsotonicRegression

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")

GAMMA = 0.2
BOUNDS = {"T": [0.05, 20.0], "a": [0.01, 10.0], "b": [-10.0, 10.0],
          "s_T": [-10.0, 10.0], "s_a": [-10.0, 10.0], "s_b": [-10.0, 10.0]}
PARAM_NAMES = {"TS": ["T"], "PS": ["a", "b"], "DA-TS": ["T", "s_T"],
               "DA-PS": ["a", "b", "s_a", "s_b"]}

# scikit-learn's _make_unique merges x values that lie within
# np.finfo(float64).resolution = 1e-15 of the first value of a group (not
# only exact ties).  Every fixture keeps distinct x (and u) values at least
# MIN_GAP apart so that an exact-equality tie rule gives the same answer.
MIN_GAP = 1e-12


# ---------------------------------------------------------------------------
# JSON helpers: full precision (repr), allow_nan=False, one case per line
# ---------------------------------------------------------------------------
def clean(o):
    if isinstance(o, dict):
        return {str(k): clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return [clean(v) for v in o.tolist()]
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        if not math.isfinite(v):
            raise ValueError("non-finite value in fixture")
        return v
    return o


def write_cases_json(path, obj):
    obj = clean(obj)
    with open(path, "w") as f:
        f.write("{\n")
        keys = list(obj)
        for i, k in enumerate(keys):
            v = obj[k]
            f.write(" %s: " % json.dumps(k))
            if isinstance(v, list) and v and isinstance(v[0], dict):
                f.write("[\n")
                for j, case in enumerate(v):
                    f.write("  " + json.dumps(case, allow_nan=False))
                    f.write(",\n" if j + 1 < len(v) else "\n")
                f.write(" ]")
            else:
                f.write(json.dumps(v, allow_nan=False))
            f.write(",\n" if i + 1 < len(keys) else "\n")
        f.write("}\n")
    # round trip: the file must reproduce the values exactly
    with open(path) as f:
        assert json.load(f) == obj
    return os.path.getsize(path)


def close(a, b, tol=1e-12):
    return abs(a - b) <= tol * max(1.0, abs(b))


# ---------------------------------------------------------------------------
# 1. Isotonic regression
# ---------------------------------------------------------------------------
def check_gaps(x):
    ux = np.unique(np.asarray(x, dtype=np.float64))
    if len(ux) > 1:
        g = np.min(np.diff(ux))
        assert g > MIN_GAP, "distinct values only %g apart" % g


def ir_model(x, y):
    x = np.asarray(x, dtype=np.float64)   # never float32: sklearn would
    y = np.asarray(y, dtype=np.float64)   # then compute in float32
    check_gaps(x)
    m = IsotonicRegression(out_of_bounds="clip", y_min=0, y_max=1,
                           increasing=True)
    m.fit(x, y)
    return m


def pava_predict(x, y, q):
    """Plain weighted PAVA (exact ties merged), used only as a cross-check
    of scikit-learn: linear interpolation, clipped outside [min x, max x]."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ux, inv = np.unique(x, return_inverse=True)
    w = np.bincount(inv).astype(np.float64)
    s = np.bincount(inv, weights=y)
    blocks = []                                   # [sum, weight, count]
    for si, wi in zip(s, w):
        blocks.append([si, wi, 1])
        while len(blocks) > 1 and \
                blocks[-2][0] / blocks[-2][1] > blocks[-1][0] / blocks[-1][1]:
            b2 = blocks.pop()
            blocks[-1] = [blocks[-1][0] + b2[0], blocks[-1][1] + b2[1],
                          blocks[-1][2] + b2[2]]
    fy = np.concatenate([[b[0] / b[1]] * b[2] for b in blocks])
    fy = np.clip(fy, 0.0, 1.0)
    q = np.clip(np.asarray(q, dtype=np.float64), ux[0], ux[-1])
    if len(ux) == 1:
        return np.full(q.shape, fy[0])
    return np.interp(q, ux, fy)


def ir_predict(m, q):
    q = np.asarray(q, dtype=np.float64)
    out = m.predict(q)
    assert out.dtype == np.float64
    assert np.all((out >= 0.0) & (out <= 1.0))
    return out


def make_queries(x, m, rng, n_at=40, n_raw=20, n_between=40, n_random=20):
    """Queries below min(x), above max(x), at fitted points, between them."""
    x = np.asarray(x, dtype=np.float64)
    lo, hi = float(np.min(x)), float(np.max(x))
    q = [lo - 1.0, lo - 0.05, lo - 1e-6, lo, hi, hi + 1e-6, hi + 0.05,
         hi + 1.0]
    if lo > 0.0:
        q.append(0.0)
    if hi < 1.0:
        q.append(1.0)
    tx = np.asarray(m.X_thresholds_, dtype=np.float64)
    # exactly at the fitted (kept) points
    if len(tx) <= n_at:
        q += tx.tolist()
    else:
        q += rng.choice(tx, n_at, replace=False).tolist()
    # exactly at raw training values (some were trimmed from X_thresholds_)
    ux = np.unique(x)
    q += rng.choice(ux, min(n_raw, len(ux)), replace=False).tolist()
    # midpoints between consecutive fitted points, and 1/4 of the way
    if len(tx) > 1:
        k = rng.choice(len(tx) - 1, min(n_between, len(tx) - 1),
                       replace=False)
        q += (0.5 * (tx[k] + tx[k + 1])).tolist()
        q += (tx[k] + 0.25 * (tx[k + 1] - tx[k]))[: n_between // 2].tolist()
    # uniform in the range
    if hi > lo:
        q += rng.uniform(lo, hi, n_random).tolist()
    q = np.array(q, dtype=np.float64)
    rng.shuffle(q)
    assert np.any(q < lo) and np.any(q > hi)
    return q


def ir_case(name, x, y, q=None, rng=None, note=None):
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    m = ir_model(x, y)
    if q is None:
        q = make_queries(x, m, rng)
    q = np.asarray(q, dtype=np.float64)
    exp = ir_predict(m, q)
    assert np.allclose(exp, pava_predict(x, y, q), rtol=0, atol=1e-12), name
    c = {"name": name}
    if note:
        c["note"] = note
    c.update({"x": x, "y": y, "query": q, "expected": exp})
    return c, m, exp


def isotonic_cases():
    cases = []

    # --- hand case with one violation --------------------------------------
    x = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    y = [0, 1, 1, 0, 0, 1]
    q = [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.35, 0.4, 0.5, 0.55, 0.6, 0.7, 1.0]
    want = [0, 0, 0, 0.25, 0.5, 0.5, 0.5, 0.5, 0.5, 0.75, 1, 1, 1]
    c, m, e = ir_case("hand_violation", x, y, q, note=(
        "sorted y = 0,1,1,0,0,1; PAVA pools 1,1,0,0 into 0.5, so the fit is "
        "0, 0.5, 0.5, 0.5, 0.5, 1 at x = 0.1..0.6 (X_thresholds 0.1, 0.2, "
        "0.5, 0.6). Linear between 0.1 and 0.2 (0.15 -> 0.25) and between "
        "0.5 and 0.6 (0.55 -> 0.75); clipped to 0 below 0.1 and 1 above 0.6"))
    assert all(close(a, b) for a, b in zip(e, want)), e
    assert np.allclose(m.X_thresholds_, [0.1, 0.2, 0.5, 0.6])
    cases.append(c)

    # --- hand case, unsorted input ------------------------------------------
    x = [0.8, 0.3, 0.6, 0.1, 0.45]
    y = [1, 1, 0, 0, 0]
    q = [-0.2, 0.1, 0.2, 0.3, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9]
    want = [0, 0, 1 / 6, 1 / 3, 1 / 3, 1 / 3, 1 / 3, 2 / 3, 1, 1]
    c, m, e = ir_case("hand_unsorted", x, y, q, note=(
        "input not sorted by x. Sorted: x 0.1,0.3,0.45,0.6,0.8, y 0,1,0,0,1; "
        "PAVA pools 1,0,0 into 1/3. Fit 0, 1/3, 1/3, 1/3, 1; 0.2 -> 1/6, "
        "0.7 -> 2/3"))
    assert all(close(a, b) for a, b in zip(e, want)), e
    cases.append(c)

    # --- ties in x -------------------------------------------------------------
    x = [0.7, 0.2, 0.4, 0.7, 0.9, 0.2, 0.5, 0.7, 0.4, 0.2, 0.7]
    y = [1, 1, 1, 0, 1, 0, 0, 1, 0, 0, 1]
    q = [0.0, 0.2, 0.3, 0.4, 0.45, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    t = 1 / 3
    want = [t, t, t, t, t, t, t + 0.5 * (0.75 - t), 0.75, 0.875, 1, 1]
    c, m, e = ir_case("ties_in_x", x, y, q, note=(
        "ties are merged first, keeping their counts as weights: x 0.2 "
        "(y 1,0,0 -> 1/3, w 3), 0.4 (0,1 -> 1/2, w 2), 0.5 (0, w 1), 0.7 "
        "(1,0,1,1 -> 3/4, w 4), 0.9 (1, w 1). The weighted pool of 0.4 and "
        "0.5 is (1+0)/3 = 1/3, so the fit is 1/3, 1/3, 1/3, 3/4, 1. "
        "Unweighted pooling of the tie means would give 0.25 there instead, "
        "and then pool x=0.2 too (value 5/18)"))
    assert all(close(a, b) for a, b in zip(e, want)), e
    cases.append(c)

    # --- all y equal -----------------------------------------------------------
    rng = np.random.default_rng(101)
    x = np.round(expit(rng.normal(0.0, 1.5, 20)), 6)
    c, m, e = ir_case("all_y_zero", x, np.zeros(20, int), rng=rng)
    assert np.all(e == 0.0)
    cases.append(c)
    x = np.round(expit(rng.normal(0.0, 1.5, 15)), 6)
    c, m, e = ir_case("all_y_one", x, np.ones(15, int), rng=rng)
    assert np.all(e == 1.0)
    cases.append(c)

    # --- a single distinct x ---------------------------------------------------
    x = [0.42] * 7
    y = [1, 0, 0, 1, 1, 0, 1]
    q = [0.0, 0.1, 0.41999, 0.42, 0.42001, 0.9, 1.0, 2.0]
    c, m, e = ir_case("single_distinct_x", x, y, q, note=(
        "one distinct x: the prediction is the constant mean 4/7 everywhere"))
    assert all(close(v, 4 / 7) for v in e), e
    cases.append(c)

    # --- already monotone ------------------------------------------------------
    rng = np.random.default_rng(102)
    x = np.sort(np.round(rng.uniform(0.02, 0.98, 30), 5))
    y = (x > 0.55).astype(int)
    c, m, e = ir_case("already_monotone", x, y, rng=rng, note=(
        "y = 0 for x <= 0.55 and 1 above: the fit equals y at every x; "
        "between the last 0 and the first 1 it is linear"))
    assert np.array_equal(ir_predict(m, x), y.astype(float))
    cases.append(c)

    # --- random, y ~ Bernoulli(x^1.5) -----------------------------------------
    for n, seed in [(50, 201), (500, 202), (3000, 203)]:
        rng = np.random.default_rng(seed)
        x = expit(rng.normal(0.3, 1.8, n))
        y = (rng.uniform(size=n) < x ** 1.5).astype(int)
        c, m, e = ir_case("random_%d" % n, x, y, rng=rng)
        cases.append(c)

    # --- float32 x values with many ties --------------------------------------
    rng = np.random.default_rng(204)
    n = 2000
    l32 = (np.round(rng.normal(1.0, 4.0, n) * 16.0) / 16.0).astype(
        np.float32)                                         # coarse logits
    l32[:25] = np.float32(20.0)                             # sigmoid -> 1.0f
    x32 = (np.float32(1) / (np.float32(1) + np.exp(-l32))).astype(np.float32)
    x = x32.astype(np.float64)                              # exact values
    y = (rng.uniform(size=n) < x ** 1.5).astype(int)
    perm = rng.permutation(n)
    x, y = x[perm], y[perm]
    nu = len(np.unique(x))
    assert nu < 0.6 * n and np.any(x == 1.0)
    c, m, e = ir_case("float32_ties_2000", x, y, rng=rng, note=(
        "x are float32 values (logits on a 1/16 grid through a float32 "
        "sigmoid), "
        "written exactly; %d distinct values in %d rows, 25+ rows at exactly "
        "1.0" % (nu, n)))
    cases.append(c)
    return cases


def dair_case(name, seed, n, params, true_map):
    rng = np.random.default_rng(seed)
    l = rng.normal(0.5, 2.0, n)
    z = rng.normal(0.0, 1.0, n)
    p = expit(l)
    a, b, sa, sb = true_map
    mt = a * l * phi(sa * z) + b * phi(sb * z)
    y = (rng.uniform(size=n) < expit(mt)).astype(int)
    w_s, w_d, b0 = params
    u = w_s * p + w_d * z + b0
    m = ir_model(u, y)
    ulo, uhi = float(np.min(u)), float(np.max(u))

    # queries: training points, fresh points, extremes out of range
    k = rng.choice(n, 40, replace=False)
    qp = list(p[k])
    qz = list(z[k])
    qp += list(expit(rng.normal(0.5, 2.0, 40)))
    qz += list(rng.normal(0.0, 1.0, 40))
    qp += [0.0, 1.0, 0.0, 1.0, 0.5, 0.5, 1e-9, 1 - 1e-9, float(p.min()),
           float(p.max())]
    qz += [-6.0, 6.0, 6.0, -6.0, -8.0, 8.0, 0.0, 0.0, float(z[p.argmin()]),
           float(z[p.argmax()])]
    qp, qz = np.array(qp), np.array(qz)
    qu = w_s * qp + w_d * qz + b0
    assert np.any(qu < ulo) and np.any(qu > uhi), name
    exp = ir_predict(m, qu)
    assert np.allclose(exp, pava_predict(u, y, qu), rtol=0, atol=1e-12), name
    if w_d == 0.0:
        # an increasing affine map of p leaves the isotonic fit unchanged
        e2 = ir_predict(ir_model(p, y), qp)
        assert np.allclose(exp, e2, rtol=0, atol=1e-12), name
    return {"name": name, "p": p, "z": z, "y": y, "params": list(params),
            "query_p": qp, "query_z": qz, "query_u": qu, "expected": exp,
            "u_range": [ulo, uhi]}


def dair_cases():
    tm = (0.6, -0.3, 1.5, -1.0)
    return [
        dair_case("dair_basic_500", 301, 500, (1.0, 0.3, 0.0), tm),
        dair_case("dair_wd_zero_800", 302, 800, (0.8, 0.0, 0.1), tm),
        dair_case("dair_negative_wd_2000", 303, 2000, (0.7, -0.45, 0.2), tm),
        dair_case("dair_large_wd_200", 304, 200, (1.5, 2.0, -1.0),
                  (1.2, 0.4, -0.8, 2.0)),
    ]


# ---------------------------------------------------------------------------
# 2. Parametric NLL optima
# ---------------------------------------------------------------------------
def phi(x):
    return 1.0 + GAMMA * np.tanh(x)


def dphi(x):
    """d/dx phi(x) = gamma sech^2(x)."""
    t = np.tanh(x)
    return GAMMA * (1.0 - t * t)


def mapping(method, th, l, z):
    """Calibrated logit m and its Jacobian dm/dtheta (n x k)."""
    if method == "TS":
        (T,) = th
        m = l / T
        J = np.stack([-m / T], axis=1)
    elif method == "PS":
        a, b = th
        m = a * l + b
        J = np.stack([l, np.ones_like(l)], axis=1)
    elif method == "DA-TS":
        T, s = th
        f = phi(s * z)
        m = l / (T * f)
        J = np.stack([-m / T, -m * dphi(s * z) * z / f], axis=1)
    elif method == "DA-PS":
        a, b, sa, sb = th
        fa, fb = phi(sa * z), phi(sb * z)
        m = a * l * fa + b * fb
        J = np.stack([l * fa, fb, a * l * dphi(sa * z) * z,
                      b * dphi(sb * z) * z], axis=1)
    else:
        raise ValueError(method)
    return m, J


def nll(method, th, l, z, y):
    m, _ = mapping(method, th, l, z)
    return float(np.mean(np.logaddexp(0.0, m) - y * m))


def nll_grad(method, th, l, z, y):
    m, J = mapping(method, th, l, z)
    f = float(np.mean(np.logaddexp(0.0, m) - y * m))
    r = expit(m) - y
    g = (J * r[:, None]).mean(axis=0)
    return f, g


def num_hessian(method, th, l, z, y):
    th = np.asarray(th, dtype=np.float64)
    k = len(th)
    H = np.empty((k, k))
    for i in range(k):
        h = 1e-5 * max(1.0, abs(th[i]))
        e = np.zeros(k)
        e[i] = h
        gp = nll_grad(method, th + e, l, z, y)[1]
        gm = nll_grad(method, th - e, l, z, y)[1]
        H[:, i] = (gp - gm) / (2 * h)
    return 0.5 * (H + H.T)


def check_gradient(method, th, l, z, y):
    th = np.asarray(th, dtype=np.float64)
    g = nll_grad(method, th, l, z, y)[1]
    for i in range(len(th)):
        h = 1e-6 * max(1.0, abs(th[i]))
        e = np.zeros(len(th))
        e[i] = h
        fd = (nll(method, th + e, l, z, y) - nll(method, th - e, l, z, y)) \
            / (2 * h)
        assert abs(fd - g[i]) <= 1e-7 * max(1.0, abs(g[i])), (method, i)


def starts(method):
    if method == "TS":
        return [[t] for t in (0.1, 0.5, 1.0, 2.0, 5.0, 15.0)]
    if method == "PS":
        return [[a, b] for a in (0.1, 1.0, 4.0) for b in (-3.0, 0.0, 3.0)]
    if method == "DA-TS":
        return [[t, s] for t in (0.3, 1.0, 3.0)
                for s in (-6.0, -2.0, -0.5, 0.5, 2.0, 6.0)]
    if method == "DA-PS":
        return [[a, b, sa, sb] for a in (0.3, 1.0, 3.0)
                for b in (-2.0, 0.0, 2.0)
                for sa in (-4.0, -1.0, 1.0, 4.0)
                for sb in (-4.0, -1.0, 1.0, 4.0)]
    raise ValueError(method)


def fit(method, l, z, y):
    names = PARAM_NAMES[method]
    bnds = [tuple(BOUNDS[nm]) for nm in names]

    def fun(th):
        return nll_grad(method, th, l, z, y)

    results = []
    for x0 in starts(method):
        r = minimize(fun, np.array(x0, float), jac=True, method="L-BFGS-B",
                     bounds=bnds,
                     options={"ftol": 1e-15, "gtol": 1e-14, "maxiter": 20000,
                              "maxfun": 50000, "maxls": 50})
        results.append((float(r.fun), r.x.copy()))
    results.sort(key=lambda t: t[0])
    best_f, th = results[0]
    n_same = sum(1 for f, x in results
                 if f - best_f <= 1e-10 and np.allclose(x, th, atol=1e-4))

    # Newton polish with a finite-difference Hessian of the analytic gradient
    f, g = nll_grad(method, th, l, z, y)
    for _ in range(50):
        if np.linalg.norm(g) < 1e-14:
            break
        H = num_hessian(method, th, l, z, y)
        step = np.linalg.solve(H, g)
        t = 1.0
        improved = False
        while t > 1e-6:
            cand = th - t * step
            if any(not (lo < v < hi) for (lo, hi), v in zip(bnds, cand)):
                t *= 0.5
                continue
            fc, gc = nll_grad(method, cand, l, z, y)
            if fc <= f + 1e-16 and np.linalg.norm(gc) < np.linalg.norm(g):
                th, f, g = cand, fc, gc
                improved = True
                break
            t *= 0.5
        if not improved:
            break

    for nm, v in zip(names, th):
        lo, hi = BOUNDS[nm]
        assert lo + 1e-3 * (hi - lo) < v < hi - 1e-3 * (hi - lo), \
            (method, nm, v, "optimum at a bound")
    assert f <= best_f + 1e-15
    H = num_hessian(method, th, l, z, y)
    eig = np.linalg.eigvalsh(H)
    assert np.all(eig > 0), (method, eig)
    gn = float(np.linalg.norm(g))
    assert gn < 1e-9, (method, gn)
    check_gradient(method, th, l, z, y)
    f = nll(method, th, l, z, y)
    return {"params": th, "nll": f, "grad_norm": gn,
            "hessian_eigenvalues": eig,
            "starts": len(results), "starts_reaching_best": n_same}


def parametric_case(name, seed, n, true_map, mu=0.5, sd=2.0):
    rng = np.random.default_rng(seed)
    l = rng.normal(mu, sd, n)
    z = rng.normal(0.0, 1.0, n)
    a, b, sa, sb = true_map
    mt = a * l * phi(sa * z) + b * phi(sb * z)
    y = (rng.uniform(size=n) < expit(mt)).astype(np.float64)
    # gradient checks at arbitrary points
    for method, th in [("TS", [1.3]), ("PS", [0.7, -0.2]),
                       ("DA-TS", [1.4, -0.9]),
                       ("DA-PS", [0.8, -0.4, 1.1, -0.7])]:
        check_gradient(method, th, l, z, y)
    optima = {}
    for method in ["TS", "PS", "DA-TS", "DA-PS"]:
        optima[method] = fit(method, l, z, y)
    # nesting: PS contains TS (b = 0), DA-PS contains DA-TS only
    # approximately, DA-TS contains TS (s_T = 0), DA-PS contains PS
    o = optima
    assert o["PS"]["nll"] <= o["TS"]["nll"] + 1e-14
    assert o["DA-TS"]["nll"] <= o["TS"]["nll"] + 1e-14
    assert o["DA-PS"]["nll"] <= o["PS"]["nll"] + 1e-14
    return {"name": name, "n": n,
            "true_map": {"method": "DA-PS", "params": list(true_map),
                         "logit_mean": mu, "logit_sd": sd},
            "logit": l, "z": z, "y": y.astype(int), "optima": optima}


def parametric_cases():
    return [
        # Seeds chosen so that every optimum is interior and the Hessians are
        # not too flat (with gamma = 0.2 the s parameters are weakly
        # determined; some seeds put s_b at a bound).
        parametric_case("daps_1000", 500, 1000, (0.6, -1.0, 1.5, -1.0)),
        parametric_case("daps_2500", 501, 2500, (1.3, 0.4, -0.8, 2.0)),
        parametric_case("daps_4000", 503, 4000, (0.6, -0.3, 1.5, -1.0)),
    ]


def main():
    os.makedirs(DATA, exist_ok=True)
    iso = {"cases": isotonic_cases(), "dair_cases": dair_cases()}
    p1 = os.path.join(DATA, "isotonic_cases.json")
    s1 = write_cases_json(p1, iso)
    print("%s: %d bytes, %d IR cases, %d DA-IR cases"
          % (p1, s1, len(iso["cases"]), len(iso["dair_cases"])))

    par = {"gamma": GAMMA, "bounds": BOUNDS, "cases": parametric_cases()}
    p2 = os.path.join(DATA, "parametric_optima.json")
    s2 = write_cases_json(p2, par)
    print("%s: %d bytes, %d cases" % (p2, s2, len(par["cases"])))
    for c in par["cases"]:
        for meth, o in c["optima"].items():
            print("  %-10s %-6s nll %.17g  |g| %.2e  params %s  (%d/%d starts)"
                  % (c["name"], meth, o["nll"], o["grad_norm"],
                     np.array2string(np.asarray(o["params"]), precision=10),
                     o["starts_reaching_best"], o["starts"]))
    assert s1 < 1.5e6 and s2 < 1.5e6


if __name__ == "__main__":
    main()
