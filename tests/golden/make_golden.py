#!/usr/bin/python3
"""Regenerate the golden fixtures in tests/golden/data/.

    /usr/bin/python3 tests/golden/make_golden.py

Deterministic: every random draw comes from numpy Generators with fixed
seeds.  Expected values come from reference.py (independent of the C++ code).
"""

import json
import math
import os
import sys

import h5py
import numpy as np
from scipy.special import expit, logit as logit_fn
from scipy.stats import chi2, norm

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import reference as ref  # noqa: E402

DATA = os.path.join(HERE, "data")
GRID = [round(0.05 * k, 10) for k in range(1, 13)]        # 0.05 ... 0.60


# ---------------------------------------------------------------------------
# JSON helpers: full precision (repr), NaN/inf -> null, allow_nan=False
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
        return v if math.isfinite(v) else None
    return o


def write_json(path, obj):
    with open(path, "w") as f:
        json.dump(clean(obj), f, allow_nan=False, indent=1)
        f.write("\n")


def write_cases_json(path, obj):
    """Like write_json, but one case per line (the random cases are long)."""
    obj = clean(obj)
    with open(path, "w") as f:
        f.write("{\n")
        keys = list(obj)
        for i, k in enumerate(keys):
            v = obj[k]
            f.write(" %s: " % json.dumps(k))
            if isinstance(v, list):
                f.write("[\n")
                for j, case in enumerate(v):
                    f.write("  " + json.dumps(case, allow_nan=False))
                    f.write(",\n" if j + 1 < len(v) else "\n")
                f.write(" ]")
            else:
                f.write(json.dumps(v, allow_nan=False))
            f.write(",\n" if i + 1 < len(keys) else "\n")
        f.write("}\n")


def close(a, b, tol=1e-12):
    return abs(a - b) <= tol * max(1.0, abs(b))


# ---------------------------------------------------------------------------
# 1. classification metric cases
# ---------------------------------------------------------------------------
def metric_case(name, s, y, d, note=""):
    s = np.asarray(s, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    d = np.asarray([np.nan if v is None else v for v in d], dtype=np.float64)
    assert s.shape == y.shape == d.shape
    assert np.all(np.isfinite(d[y == 1])) and np.all(np.isnan(d[y == 0]))
    return {
        "name": name,
        "note": note,
        "s": s, "y": y, "center_dist": d,
        "expected": {
            "dece": ref.dece(s, y),
            "laece": ref.laece(s, y, d),
            "laace": ref.laace(s, y, d),
            "nll": ref.nll(s, y),
            "brier": ref.brier(s, y),
        },
        "reliability": ref.reliability(s, y, d),
    }


def random_metric_case(name, seed, n, conf_to_prob, note):
    rng = np.random.default_rng(seed)
    s = rng.beta(1.2, 1.5, n)
    y = (rng.random(n) < conf_to_prob(s)).astype(np.int64)
    d = np.where(y == 1, np.minimum(np.abs(rng.normal(0.0, 0.7, n)), 2.0), np.nan)
    return metric_case(name, s, y, [None if np.isnan(v) else v for v in d], note)


def build_metric_cases():
    cases = []

    # hand_two: s=[0.9, 0.1], y=[1, 0], d=[0.5, -]
    #   bins 22 (0.9*25=22.5) and 2 (0.1*25=2.5), one detection each
    #   D-ECE = 0.5*|0.9-1| + 0.5*|0.1-0| = 0.1              -> 10 %
    #   lq = [1-0.5/2, 0] = [0.75, 0]
    #   LaECE = 0.5*|0.9-0.75| + 0.5*0.1 = 0.125             -> 12.5 %
    #   LaACE = (0.15 + 0.1)/2 = 0.125                        -> 12.5 %
    #   NLL = -(ln 0.9 + ln 0.9)/2 = -ln 0.9 = 0.10536051565782628
    #   Brier = (0.01 + 0.01)/2 = 0.01
    c = metric_case("hand_two", [0.9, 0.1], [1, 0], [0.5, None],
                    "D-ECE 10, LaECE 12.5, LaACE 12.5, NLL -ln0.9, Brier 0.01")
    e = c["expected"]
    assert close(e["dece"], 10.0) and close(e["laece"], 12.5) and close(e["laace"], 12.5)
    assert close(e["nll"], -math.log(0.9)) and close(e["brier"], 0.01)
    cases.append(c)

    # hand_three_same_bin: s=[0.41,0.42,0.43] all in bin 10 (x25 = 10.25,10.5,10.75)
    #   y=[1,1,0], d=[0, 2, -]  -> lq=[1, 0, 0]
    #   D-ECE = |0.42 - 2/3| = 0.24666...                     -> 24.666... %
    #   LaECE = |0.42 - 1/3| = 0.08666...                     -> 8.666... %
    #   LaACE = (0.59 + 0.42 + 0.43)/3 = 0.48                 -> 48 %
    #   NLL = -(ln .41 + ln .42 + ln .57)/3
    #   Brier = (0.59^2 + 0.58^2 + 0.43^2)/3 = 0.8694/3
    c = metric_case("hand_three_same_bin", [0.41, 0.42, 0.43], [1, 1, 0],
                    [0.0, 2.0, None],
                    "one bin; D-ECE |0.42-2/3|, LaECE |0.42-1/3|, LaACE 48")
    e = c["expected"]
    assert close(e["dece"], 100 * abs(0.42 - 2 / 3), 1e-9)
    assert close(e["laece"], 100 * abs(0.42 - 1 / 3), 1e-9)
    assert close(e["laace"], 48.0, 1e-9)
    assert close(e["nll"], -(math.log(.41) + math.log(.42) + math.log(.57)) / 3)
    assert close(e["brier"], 0.8694 / 3, 1e-9)
    cases.append(c)

    # edges_and_extremes: s=[0.0, 0.04, 0.08, 0.5, 1.0], y=[0,1,0,1,1],
    #   d=[-, 1.0, -, 0.4, 0.0]   bins 0, 1, 2, 12, 24 (1.0 clamps to B-1)
    #   D-ECE = (0 + 0.96 + 0.08 + 0.5 + 0)/5 = 0.308         -> 30.8 %
    #   lq = [0, 0.5, 0, 0.8, 1]
    #   LaECE = (0 + 0.46 + 0.08 + 0.3 + 0)/5 = 0.168         -> 16.8 %
    #   LaACE = same (one detection per bin)                  -> 16.8 %
    #   NLL (clipped 1e-6): [-ln(1-1e-6), -ln .04, -ln .92, ln 2, -ln(1-1e-6)]/5
    #   Brier (clipped): (1e-12 + .9216 + .0064 + .25 + 1e-12)/5
    c = metric_case("edges_and_extremes", [0.0, 0.04, 0.08, 0.5, 1.0],
                    [0, 1, 0, 1, 1], [None, 1.0, None, 0.4, 0.0],
                    "s exactly 0, 1 and on bin edges; clipping in NLL/Brier")
    e = c["expected"]
    assert close(e["dece"], 30.8, 1e-9) and close(e["laece"], 16.8, 1e-9)
    assert close(e["laace"], 16.8, 1e-9)
    nll_hand = (-2 * math.log(1 - 1e-6) - math.log(0.04) - math.log(0.92)
                + math.log(2.0)) / 5
    assert close(e["nll"], nll_hand, 1e-12)
    assert close(e["brier"], (2e-12 + 0.9216 + 0.0064 + 0.25) / 5, 1e-12)
    assert c["reliability"]["count"][0] == 1 and c["reliability"]["count"][24] == 1
    assert c["reliability"]["count"][1] == 1 and c["reliability"]["count"][2] == 1
    cases.append(c)

    # no_true_positives: s=[0.3, 0.6, 0.95], y=0 (bins 7, 15, 23)
    #   D-ECE = LaECE = LaACE = (0.3+0.6+0.95)/3 = 0.61666... -> 61.666... %
    c = metric_case("no_true_positives", [0.3, 0.6, 0.95], [0, 0, 0],
                    [None, None, None], "no TP: D-ECE = LaECE = LaACE = 61.67")
    e = c["expected"]
    for k in ("dece", "laece", "laace"):
        assert close(e[k], 100 * 1.85 / 3, 1e-9)
    cases.append(c)

    # perfect_bin: five detections at 0.2 with one TP (d = 1 -> lq 0.5)
    #   D-ECE = |0.2 - 0.2| = 0; LaECE = |0.2 - 0.1| = 10 %; LaACE = (0.3 + 4*0.2)/5 = 22 %
    c = metric_case("perfect_bin", [0.2] * 5, [1, 0, 0, 0, 0],
                    [1.0, None, None, None, None], "D-ECE 0, LaECE 10, LaACE 22")
    e = c["expected"]
    assert close(e["dece"], 0.0) and close(e["laece"], 10.0, 1e-9)
    assert close(e["laace"], 22.0, 1e-9)
    cases.append(c)

    # single_detection: s=0.7, y=1, d=2 (lq = 0): D-ECE 30, LaECE 70, LaACE 70
    c = metric_case("single_detection", [0.7], [1], [2.0],
                    "TP at d = tau: lq 0; D-ECE 30, LaECE 70, LaACE 70")
    e = c["expected"]
    assert close(e["dece"], 30.0, 1e-9) and close(e["laece"], 70.0, 1e-9)
    cases.append(c)

    # center_dist_above_tau: matched d = 3 is clamped by min(d, 2) -> lq 0.
    #   s=[0.6,0.6] same bin, lq=[0,1]: LaECE = |0.6-0.5| = 10 %, LaACE = (0.6+0.4)/2 = 50 %
    c = metric_case("center_dist_above_tau", [0.6, 0.6], [1, 1], [3.0, 0.0],
                    "d > tau exercises min(d, tau); real files never have it")
    e = c["expected"]
    assert close(e["laece"], 10.0, 1e-9) and close(e["laace"], 50.0, 1e-9)
    cases.append(c)

    # all_bin_edges: s = k/25, k = 0..25 (each lands in bin k, 25 -> 24)
    k = np.arange(26)
    s = k / 25.0
    y = (k % 2).astype(np.int64)
    d = [float(0.08 * kk) if yy else None for kk, yy in zip(k, y)]
    c = metric_case("all_bin_edges", s, y, d, "s = k/25 exactly: bin k (k=25 -> 24)")
    assert c["reliability"]["count"] == [1] * 24 + [2]
    cases.append(c)

    # just_below_edges: s = nextafter(k/25, 0), k = 1..25.  The product s * 25 is
    # rounded in float64, so for k = 5, 10, 17, 20, 23 it rounds back up to k and
    # floor gives bin k; for the other k it gives bin k-1.  This pins the letter
    # of "min(floor(s * B), B - 1)" computed in double (not s < (b+1)/B tests).
    s = np.nextafter(np.arange(1, 26) / 25.0, 0.0)
    y = (np.arange(25) % 3 == 0).astype(np.int64)
    d = [0.5 if yy else None for yy in y]
    c = metric_case("just_below_edges", s, y, d,
                    "s one ulp below k/25; float64 floor(s*25) is k-1 except "
                    "k = 5, 10, 17, 20, 23 where s*25 rounds to k")
    bins = np.floor(s * 25).astype(int)
    assert [int(k) for k in np.flatnonzero(bins == np.arange(1, 26)) + 1] == [5, 10, 17, 20, 23]
    cases.append(c)

    cases.append(random_metric_case(
        "random_calibrated_200", 101, 200, lambda s: s,
        "y ~ Bernoulli(s): D-ECE small but noisy"))
    cases.append(random_metric_case(
        "random_overconfident_1000", 102, 1000, lambda s: 0.5 + 0.6 * (s - 0.5),
        "y ~ Bernoulli(0.5 + 0.6 (s - 0.5))"))
    cases.append(random_metric_case(
        "random_underconfident_2000", 103, 2000,
        lambda s: expit(2.5 * logit_fn(np.clip(s, 1e-9, 1 - 1e-9))),
        "y ~ Bernoulli(sigmoid(2.5 logit(s)))"))
    return cases


# ---------------------------------------------------------------------------
# 2. MCA cases
# ---------------------------------------------------------------------------
def mca_case(name, kind, gt, mu, var, note=""):
    gt = np.asarray(gt, dtype=np.float64)
    mu = np.asarray(mu, dtype=np.float64)
    var = np.asarray(var, dtype=np.float64)
    r = ref.standardised_residuals(gt, mu, var, kind)
    return {
        "name": name, "kind": kind, "note": note,
        "gt": gt, "mu": mu, "var": var,
        "expected": {
            "mca": ref.mca_from_residuals(r),
            "mca_toolbox": ref.mca_toolbox_from_residuals(r),
            "coverage": ref.coverage(r),
            "coverage_toolbox": ref.toolbox_coverage(r),
        },
    }


def build_mca_cases():
    cases = []
    # hand_two_linear: r = [1, 0].  c_0 = 1/2 (r = 0 counts), c_k = 1/2 while
    #   q_k < 1, i.e. p_k < 2 Phi(1) - 1 = 0.6827 (k <= 68), then 1 (k >= 69).
    #   trapezoid of |c - p|: [0,.5]: .125, [.5,.68]: .18^2/2 = .0162,
    #   [.68,.69]: .01*(.18+.31)/2 = .00245, [.69,1]: .31^2/2 = .04805
    #   MCA = 0.1917 -> 19.17 %
    c = mca_case("hand_two_linear", "linear", [1.0, 0.0], [0.0, 0.0], [1.0, 1.0],
                 "r = [1, 0]: MCA 19.17")
    assert close(c["expected"]["mca"], 19.17, 1e-9)
    assert c["expected"]["coverage"][0] == 0.5 and c["expected"]["coverage"][68] == 0.5
    assert c["expected"]["coverage"][69] == 1.0
    cases.append(c)

    # hand_yaw_wrap: gt 3.1, mu -3.1: residual 6.2 wraps to 6.2 - 2 pi = -0.0831853,
    #   kappa 100 -> sigma 0.1, r = -0.831853; 2 Phi(0.831853) - 1 = 0.5945, so
    #   c_k = 0 for k <= 59 and 1 for k >= 60.
    #   MCA = .59^2/2 + .01*(.59+.40)/2 + .4^2/2 = .17405 + .00495 + .08 = .259 -> 25.9 %
    #   (without the wrap r = 62 and MCA would be about 50 %)
    c = mca_case("hand_yaw_wrap", "yaw", [3.1], [-3.1], [100.0],
                 "wrap across +-pi: MCA 25.9")
    assert close(c["expected"]["mca"], 25.9, 1e-9)
    cases.append(c)
    c = mca_case("hand_yaw_wrap_reverse", "yaw", [-3.1], [3.1], [100.0],
                 "mirror of hand_yaw_wrap: MCA 25.9")
    assert close(c["expected"]["mca"], 25.9, 1e-9)
    cases.append(c)

    # all_zero_residual: c_k = 1 for all k -> MCA = integral of (1 - p) = 50 %
    c = mca_case("all_zero_residual", "linear", [0.5, 1.5, -2.0], [0.5, 1.5, -2.0],
                 [1.0, 2.0, 3.0], "r = 0 everywhere: MCA 50")
    assert close(c["expected"]["mca"], 50.0, 1e-12)
    assert c["expected"]["coverage"][0] == 1.0
    cases.append(c)

    # yaw with exact zero residual and one at +-pi
    c = mca_case("yaw_zero_and_pi", "yaw", [0.25, 1.0, -1.0, 2.0],
                 [0.25, 1.0 - math.pi, 1.0 + 0.5, 2.0 - 0.3], [4.0, 1.0, 2.0, 9.0],
                 "exact zero yaw residual (counts in c_0) and a residual of pi")
    cases.append(c)

    # single_row_linear: r = 3 -> inside only at k = 100
    c = mca_case("single_row_linear", "linear", [0.3], [0.0], [0.01],
                 "r = 3: c_k = 0 for k < 100")
    cases.append(c)

    rng = np.random.default_rng(201)
    n = 5000
    mu = rng.normal(0, 3, n)
    sig = rng.uniform(0.2, 2.0, n)
    gt = mu + sig * rng.standard_normal(n)
    c = mca_case("calibrated_gaussian_5000", "linear", gt, mu, sig ** 2,
                 "well calibrated: MCA near 0")
    assert c["expected"]["mca"] < 1.5 and c["expected"]["mca_toolbox"] < 1.5
    cases.append(c)

    # mixed residuals with some exact zeros
    rng = np.random.default_rng(202)
    n = 300
    mu = rng.normal(0, 1, n)
    sig = rng.uniform(0.5, 1.5, n)
    gt = mu + sig * rng.standard_normal(n)
    gt[:15] = mu[:15]
    cases.append(mca_case("gaussian_with_exact_zeros_300", "linear", gt, mu, sig ** 2,
                          "15 exact zero residuals"))

    rng = np.random.default_rng(203)
    n = 2000
    mu = rng.normal(0, 1, n)
    sig = rng.uniform(0.3, 1.0, n)
    gt = mu + 2.0 * sig * rng.standard_normal(n)
    c = mca_case("overconfident_gaussian_2000", "linear", gt, mu, sig ** 2,
                 "true spread 2x predicted sigma")
    assert c["expected"]["mca"] > 10
    cases.append(c)

    rng = np.random.default_rng(204)
    gt = mu + 0.5 * sig * rng.standard_normal(n)
    c = mca_case("underconfident_gaussian_2000", "linear", gt, mu, sig ** 2,
                 "true spread 0.5x predicted sigma")
    assert c["expected"]["mca"] > 10
    cases.append(c)

    # heavy tails: coverage crosses the diagonal, toolbox polygon splits
    rng = np.random.default_rng(205)
    n = 1500
    mu = rng.normal(0, 1, n)
    sig = np.full(n, 0.8)
    gt = mu + sig * rng.standard_t(2.5, n) * 0.75
    cases.append(mca_case("student_t_crossing_1500", "linear", gt, mu, sig ** 2,
                          "coverage curve crosses the diagonal"))

    # yaw near +-pi, calibrated and over-concentrated
    rng = np.random.default_rng(206)
    n = 1000
    gt = np.where(rng.random(n) < 0.5, 1, -1) * rng.uniform(2.9, math.pi, n)
    gt = np.where(gt >= math.pi, -math.pi, gt)
    kappa = rng.uniform(20, 200, n)
    mu = ref.wrap_angle(gt + rng.standard_normal(n) / np.sqrt(kappa))
    c = mca_case("yaw_near_pi_calibrated_1000", "yaw", gt, mu, kappa,
                 "gt near +-pi, mu wrapped; calibrated")
    assert c["expected"]["mca"] < 4
    cases.append(c)
    c = mca_case("yaw_near_pi_overconcentrated_1000", "yaw", gt, mu, 4.0 * kappa,
                 "kappa 4x too large (sigma half)")
    assert c["expected"]["mca"] > 10
    cases.append(c)
    return cases


# ---------------------------------------------------------------------------
# 3. KS cases
# ---------------------------------------------------------------------------
def ks_case(name, rx, ry, rz, note=""):
    return {"name": name, "note": note,
            "rx": np.asarray(rx, float), "ry": np.asarray(ry, float),
            "rz": np.asarray(rz, float),
            "expected": {"ks": ref.ks_from_residuals(rx, ry, rz)}}


def build_ks_cases():
    cases = []
    # single: M2 = 3, D = max(F(3), 1 - F(3)) = F(3) = 0.6083748237289110 -> 60.84 %
    c = ks_case("single_m2_3", [1.0], [1.0], [1.0], "D = chi2(3).cdf(3)")
    assert close(c["expected"]["ks"], 100 * chi2.cdf(3.0, 3))
    cases.append(c)
    # two: M2 = [1, 0]; sorted [0, 1]; D+ = max(.5 - 0, 1 - F(1)) = 1 - F(1)
    #   F(1) = 0.19874804309879915 -> D = 0.80125 -> 80.13 %
    c = ks_case("hand_two", [1.0, 0.0], [0.0, 0.0], [0.0, 0.0], "D = 1 - chi2(3).cdf(1)")
    assert close(c["expected"]["ks"], 100 * (1 - chi2.cdf(1.0, 3)))
    cases.append(c)
    rng = np.random.default_rng(301)
    r = rng.standard_normal((3, 3000))
    c = ks_case("calibrated_3000", r[0], r[1], r[2], "standard normal residuals")
    assert c["expected"]["ks"] < 3
    cases.append(c)
    rng = np.random.default_rng(302)
    r = rng.standard_normal((3, 1000))
    cases.append(ks_case("overdispersed_1000", 1.5 * r[0], 1.5 * r[1], 1.5 * r[2],
                         "residuals 1.5x"))
    cases.append(ks_case("underdispersed_1000", 0.6 * r[0], 0.6 * r[1], 0.6 * r[2],
                         "residuals 0.6x"))
    return cases


# ---------------------------------------------------------------------------
# 4. simulated detection files
# ---------------------------------------------------------------------------
SIZES = np.array([[4.6, 1.9, 1.7], [6.9, 2.5, 2.9], [6.4, 2.8, 3.2],
                  [11.0, 2.9, 3.5], [12.3, 2.9, 3.9], [0.5, 2.5, 1.0],
                  [2.1, 0.8, 1.5], [1.7, 0.6, 1.3], [0.7, 0.7, 1.75],
                  [0.4, 0.4, 1.1]])
ALL_THRESHOLDS = GRID + [0.99]
MARGIN = 1e-9


def simulate(seed, n_samples, sample_pool, rows_per_sample, class_weights,
             match_prob, sigma_scale, kappa_scale, logit_shift=None, logit_cap=None,
             class_logit_cap=None):
    """Simulated DETR-like detections, rows shuffled, sample ids non-contiguous."""
    rng = np.random.default_rng(seed)
    samples = np.sort(rng.choice(sample_pool, size=n_samples, replace=False))
    counts = 1 + rng.poisson(rows_per_sample - 1, size=n_samples)
    sample = np.repeat(samples, counts).astype(np.int64)
    n = sample.size
    w = np.asarray(class_weights, float)
    label = rng.choice(10, size=n, p=w / w.sum()).astype(np.int32)
    matched = rng.random(n) < np.asarray(match_prob)[label]
    logit = np.where(matched, rng.normal(0.9, 1.4, n), rng.normal(-1.7, 1.3, n))
    if logit_shift is not None:
        logit = logit + np.asarray(logit_shift)[label]
    if logit_cap is not None:
        logit = np.minimum(logit, logit_cap)
    for c, cap in (class_logit_cap or {}).items():
        over = (label == c) & (logit > cap)
        logit[over] = cap - rng.uniform(0.0, 0.5, over.sum())
    center_dist = np.full(n, np.nan)
    center_dist[matched] = np.minimum(np.abs(rng.normal(0, 0.6, matched.sum())), 2.0)
    ego = rng.uniform(2.0, 60.0, n)
    density = rng.beta(2.0, 2.0, n)

    size = SIZES[label] * rng.lognormal(0.0, 0.1, (n, 3))
    gt = np.empty((n, 7))
    gt[:, 0:2] = rng.uniform(-50, 50, (n, 2))
    gt[:, 2] = rng.normal(-1.0, 0.5, n) + size[:, 2] / 2
    gt[:, 3:6] = size
    gt[:, 6] = rng.uniform(-np.pi, np.pi, n)
    base = np.array([0.25, 0.25, 0.12, 0.15, 0.08, 0.08])[None, :] * (1 + ego / 40)[:, None]
    mean = np.empty((n, 7))
    mean[:, :6] = gt[:, :6] + base * rng.standard_normal((n, 6))
    mean[:, 3:6] = np.abs(mean[:, 3:6]) + 0.05
    kappa_true = 30.0 / (1 + ego / 20)
    mean[:, 6] = ref.wrap_angle(gt[:, 6] + rng.standard_normal(n) / np.sqrt(kappa_true))
    var = np.empty((n, 7))
    var[:, :6] = (base * np.asarray(sigma_scale)[None, :]) ** 2
    var[:, 6] = kappa_true * kappa_scale
    gt[~matched] = np.nan

    # exact special values on matched rows: d = 0, d = 2, a yaw pair 3.1 / -3.1
    tp = np.flatnonzero(matched)
    center_dist[tp[0]] = 0.0
    center_dist[tp[1]] = 2.0
    gt[tp[2], 6], mean[tp[2], 6] = 3.1, -3.1
    gt[tp[3], 6], mean[tp[3], 6] = -3.1, 3.1

    perm = rng.permutation(n)
    d = dict(sample=sample, label=label, logit=logit, matched=matched.astype(np.uint8),
             center_dist=center_dist, ego_dist=ego, density=density,
             mean=mean, var=var, gt=gt)
    return {k: v[perm] for k, v in d.items()}


def enforce_margins(d, fdtype):
    """Keep computed quantities away from decision boundaries by >= MARGIN.

    The C++ computes sigmoid and standardised residuals itself, possibly with
    last-ulp differences; so no stored logit may put sigmoid within MARGIN of
    a threshold or a bin edge, and no standardised residual within MARGIN of a
    coverage bound.  Offending rows are nudged and the check repeated.
    """
    edges = np.arange(26) / 25.0
    bounds = np.concatenate([np.array(ALL_THRESHOLDS), edges])
    q_std = norm.ppf(0.5 + ref.MCA_LEVELS[1:100] / 2)
    q_tb = np.concatenate([norm.ppf(0.5 + ref.TOOLBOX_LEVELS[1:99] / 2),
                           -norm.ppf(0.5 - ref.TOOLBOX_LEVELS[1:99] / 2)])
    qs = np.concatenate([q_std, q_tb])
    for _ in range(50):
        changed = False
        s = expit(d["logit"].astype(fdtype).astype(np.float64))
        bad = np.min(np.abs(s[:, None] - bounds[None, :]), axis=1) < MARGIN
        if bad.any():
            d["logit"][bad] += 1e-3
            changed = True
        if "gt" in d:
            m = d["matched"].astype(bool)
            gt = d["gt"].astype(fdtype).astype(np.float64)
            mu = d["mean"].astype(fdtype).astype(np.float64)
            var = d["var"].astype(fdtype).astype(np.float64)
            for key in ("var", "var_calibrated"):
                if key not in d:
                    continue
                v = d[key].astype(fdtype).astype(np.float64)
                for j in range(7):
                    r = ref.standardised_residuals(gt[m, j], mu[m, j], v[m, j],
                                                   "yaw" if j == 6 else "linear")
                    a = np.abs(r)
                    badj = (a > 0) & (np.min(np.abs(a[:, None] - qs[None, :]), axis=1) < MARGIN)
                    if badj.any():
                        rows = np.flatnonzero(m)[badj]
                        d["mean"][rows, j] += 1e-4 * np.sqrt(var[rows, j] if j < 6
                                                             else 1 / var[rows, j])
                        changed = True
        if not changed:
            return
    raise RuntimeError("could not enforce margins")


def write_h5(path, d, fdtype, class_names=ref.NUSCENES_CLASSES, split="val",
             extra_attrs=None, version_dtype=np.int64, float_overrides=None):
    float_overrides = float_overrides or {}
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "calib.detections"
        f.attrs.create("schema_version", 1, dtype=version_dtype)
        f.attrs.create("class_names", class_names, dtype=h5py.string_dtype("utf-8"))
        f.attrs["split"] = split
        for k, v in (extra_attrs or {}).items():
            f.attrs[k] = v
        g = f.create_group("detections")
        g.create_dataset("sample", data=d["sample"].astype(np.int64))
        g.create_dataset("label", data=d["label"].astype(np.int32))
        g.create_dataset("matched", data=d["matched"].astype(np.uint8))
        for k in ("logit", "center_dist", "ego_dist", "density", "mean", "var", "gt",
                  "score_calibrated", "var_calibrated"):
            if k in d:
                g.create_dataset(k, data=d[k].astype(float_overrides.get(k, fdtype)))


def check_file(path):
    """Sanity checks of DESIGN section 3 on what was written."""
    with h5py.File(path, "r") as f:
        g = f["detections"]
        m = g["matched"][...].astype(bool)
        cd = g["center_dist"][...]
        assert np.all(np.isfinite(cd[m])) and np.all((cd[m] >= 0) & (cd[m] <= 2))
        assert np.all(np.isnan(cd[~m]))
        assert np.all(np.isfinite(g["logit"][...]))
        lab = g["label"][...]
        assert lab.min() >= 0 and lab.max() < len(f.attrs["class_names"])
        if "gt" in g:
            gt = g["gt"][...]
            assert np.all(np.isfinite(gt[m])) and np.all(np.isnan(gt[~m]))
            for k in ("var", "var_calibrated"):
                if k in g:
                    v = g[k][...]
                    assert np.all(np.isfinite(v)) and np.all(v > 0)
            assert np.all(np.isfinite(g["mean"][...]))
        if "density" in g:
            dd = g["density"][...]
            assert np.all((dd >= 0) & (dd <= 1))
        s = g["sample"][...]
        assert np.any(np.diff(s) < 0), "rows should not be sorted by sample"
    size = os.path.getsize(path)
    assert size < 300 * 1024, (path, size)
    return size


def build_files():
    files = []
    pool = np.arange(0, 6000)
    cw_full = [0.30, 0.12, 0.04, 0.05, 0.04, 0.12, 0.015, 0.015, 0.22, 0.08]
    mp_full = [0.55, 0.40, 0.25, 0.45, 0.30, 0.50, 0.35, 0.35, 0.45, 0.50]

    # val_f32: float32, all datasets, part test f=0.4, default grid
    d = simulate(401, 150, pool, 13, cw_full, mp_full,
                 sigma_scale=[0.8, 1.0, 1.3, 1.0, 0.7, 1.2], kappa_scale=1.5)
    enforce_margins(d, np.float32)
    files.append(("val_f32", d, np.float32, {},
                  dict(part="test", calib_fraction=0.4, thresholds=GRID),
                  "float32 floats, all 10 classes (motorcycle/bicycle rare), "
                  "part test f=0.4, default grid"))

    # val_f64: float64, part calib with f=0.57 and S=100 (0.57*100 = 56.99999999999999
    # -> floor 56 calibration samples), some exact zero x residuals
    d = simulate(402, 100, pool * 3 + 7, 10, cw_full, mp_full,
                 sigma_scale=[1.1, 0.9, 1.0, 1.4, 1.0, 0.8], kappa_scale=0.6)
    tp = np.flatnonzero(d["matched"].astype(bool))
    d["gt"][tp[10:14], 0] = d["mean"][tp[10:14], 0]
    enforce_margins(d, np.float64)
    assert len(np.unique(d["sample"])) == 100 and math.floor(0.57 * 100) == 56
    files.append(("val_f64", d, np.float64, {},
                  dict(part="calib", calib_fraction=0.57, thresholds=GRID),
                  "float64 floats, part calib f=0.57 with S=100 "
                  "(floor(0.57*100) = 56 in float64), exact zero x residuals"))

    # noreg: no mean/var/gt, mixed float widths, int32 schema_version
    d = simulate(403, 200, pool, 15, cw_full, mp_full,
                 sigma_scale=[1.0] * 6, kappa_scale=1.0)
    for k in ("mean", "var", "gt"):
        del d[k]
    enforce_margins(d, np.float64)
    files.append(("noreg", d, np.float32,
                  dict(version_dtype=np.int32, float_overrides={"logit": np.float64}),
                  dict(part="test", calib_fraction=0.4, thresholds=GRID),
                  "no mean/var/gt (regression metrics null), logit float64 with "
                  "other floats float32, schema_version stored as int32"))

    # calibrated: score_calibrated (incl. exact 0, 1, bin edges) and var_calibrated
    d = simulate(404, 80, pool, 10, cw_full, mp_full,
                 sigma_scale=[0.7, 0.7, 0.7, 1.3, 1.3, 1.3], kappa_scale=2.0)
    d["score_calibrated"] = expit(0.6 * d["logit"] - 0.3)
    d["var_calibrated"] = d["var"] * np.array([1.6, 1.5, 1.9, 0.6, 0.7, 0.55, 0.5])
    uniq = np.unique(d["sample"])
    test_rows = np.flatnonzero(np.isin(d["sample"], uniq[math.floor(0.4 * len(uniq)):]))
    special = [0.0, 1.0, 0.04, 0.08, 0.5, 0.96, 0.0, 1.0]
    rows = test_rows[:len(special)]
    d["score_calibrated"][rows] = special
    d["logit"][rows] = 1.5                       # selected at every grid threshold
    enforce_margins(d, np.float64)
    assert np.any(d["matched"][rows] == 1) and np.any(d["matched"][rows] == 0)
    files.append(("calibrated", d, np.float64, {},
                  dict(part="test", calib_fraction=0.4, thresholds=GRID),
                  "score_calibrated (with exact 0.0, 1.0, 0.04, 0.08, 0.5, 0.96) and "
                  "var_calibrated measured; thresholds still on sigmoid(logit)"))

    # sparse_classes: only car, barrier (no TP ever), pedestrian, traffic_cone
    # (logit capped at -0.75, sigmoid < 0.3208: present at thresholds <= 0.30
    # only); part all; 0.99 selects nothing (all logits <= 4, sigmoid < 0.983)
    cw = [0.45, 0, 0, 0, 0, 0.15, 0, 0, 0.30, 0.10]
    mp = [0.55, 0, 0, 0, 0, 0.0, 0, 0, 0.45, 0.5]
    shift = [0, 0, 0, 0, 0, 0, 0, 0, 0, -2.5]
    d = simulate(405, 40, pool, 30, cw, mp, sigma_scale=[1.0, 1.2, 0.9, 1.0, 1.0, 1.0],
                 kappa_scale=1.0, logit_shift=shift, logit_cap=4.0,
                 class_logit_cap={9: -0.75})
    enforce_margins(d, np.float32)
    files.append(("sparse_classes", d, np.float32,
                  dict(split="val", extra_attrs={"corruption": "snow", "severity": 2}),
                  dict(part="all", calib_fraction=0.4, thresholds=GRID + [0.99]),
                  "6 classes without detections, barrier without any TP, traffic_cone "
                  "only at thresholds <= 0.30; part all; threshold 0.99 selects nothing; "
                  "corruption/severity attributes"))
    return files


def main():
    os.makedirs(DATA, exist_ok=True)
    mc = {"cases": build_metric_cases(), "mca_cases": build_mca_cases(),
          "ks_cases": build_ks_cases(),
          "notes": "Generated by tests/golden/make_golden.py from reference.py. "
                   "Percent: dece, laece, laace, mca, mca_toolbox, ks. nll in nats "
                   "per detection, brier a mean. center_dist null = unmatched."}
    write_cases_json(os.path.join(DATA, "metric_cases.json"), mc)
    print("metric_cases.json: %d cases, %d mca_cases, %d ks_cases"
          % (len(mc["cases"]), len(mc["mca_cases"]), len(mc["ks_cases"])))

    for name, d, fdtype, wopts, settings, desc in build_files():
        path = os.path.join(DATA, name + ".h5")
        write_h5(path, d, fdtype, **wopts)
        size = check_file(path)
        res = ref.evaluate(path, settings["part"], settings["calib_fraction"],
                           settings["thresholds"])
        out = {"file": name + ".h5", "description": desc, "settings": settings,
               "expected": res}
        if "gt" in d:
            res_tb = ref.evaluate(path, settings["part"], settings["calib_fraction"],
                                  settings["thresholds"], mca_variant="toolbox")
            out["expected_mca_toolbox"] = res_tb
        write_json(os.path.join(DATA, name + ".expected.json"), out)
        n = d["sample"].size
        S = len(np.unique(d["sample"]))
        print("%s.h5: %d rows, %d samples, %d bytes; metrics %s"
              % (name, n, S, size,
                 {k: (None if v is None else round(v, 4))
                  for k, v in res["metrics"].items()}))


if __name__ == "__main__":
    main()
