"""ConfidenceCalibrator and VarianceCalibrator: scikit-learn's parameter
convention, the CLI's fit-and-apply on the same rows, and the independent
Python reference of tests/golden (scipy optima, scikit-learn isotonic fits)."""

import json

import numpy as np
import pytest

import calib

from conftest import without_seconds


def test_parameters_follow_scikit_learn():
    c = calib.ConfidenceCalibrator()
    assert c.get_params() == dict(method="DA-PS", scope="classwise", gamma=0.2, fitter="auto",
                                  seed=0, objective="nll", min_class_samples=50, hb_bins=15,
                                  threads=0, class_names=None, search=None)
    assert c.set_params(method="TS", gamma=0.5) is c
    assert c.get_params()["method"] == "TS" and c.gamma == 0.5
    with pytest.raises(ValueError, match="invalid parameter 'temperature'"):
        c.set_params(temperature=2)
    # The constructor stores what it is given; fit checks it.
    bad = calib.ConfidenceCalibrator(method="nonsense")
    assert bad.method == "nonsense"
    with pytest.raises(ValueError, match=r"^method \(task cls\): 'nonsense' is not a classification method; use TS, PS"):
        bad.fit(np.zeros(3), np.array([0, 1, 0]))
    v = calib.VarianceCalibrator(scope="global")
    assert v.get_params()["method"] == "DA-TS" and v.get_params()["gamma"] == 0.3
    # A clone as scikit-learn makes one: type(est)(**est.get_params()).
    assert type(v)(**v.get_params()).get_params() == v.get_params()
    with pytest.raises(ValueError, match="not fitted yet"):
        v.transform(np.ones((2, 7)))
    # search takes calib.fit's search settings, and only those.
    typo = calib.ConfidenceCalibrator(method="TS", scope="global", search={"popsize": 20})
    with pytest.raises(ValueError, match=r"search has 'popsize'; its keys are bounds, de_strategy"):
        typo.fit(np.zeros(3), np.array([0, 1, 0]))


def same_fits(a, b):
    """Two artefact documents with the same fits, parameters and records, but
    for wall times and the input block (a file's path and hash, or none)."""
    strip = lambda d: {k: v for k, v in without_seconds(d).items() if k != "input"}  # noqa: E731
    return strip(a) == strip(b)


def test_zero_one_labels_other_values_are_refused_with_the_row():
    logit = np.zeros(4)
    for matched, words in [(np.array([0, 1, 2, 1]), "row 2: matched is 2; it must be 0 or 1"),
                           (np.array([0.0, 0.5, 1.0, 1.0]), "row 1: matched is 0.5; it must be 0 or 1"),
                           (np.array([0.0, np.nan, 1.0, 1.0]), "row 1: matched is nan; it must be 0 or 1"),
                           (np.array([0, -1, 1, 1]), "row 1: matched is -1; it must be 0 or 1"),
                           (np.array(["0", "1", "0", "1"]), "must hold 0/1 labels as int, float or bool; got dtype <U1")]:
        with pytest.raises(ValueError) as e:
            calib.ConfidenceCalibrator(method="TS", scope="global").fit(logit, matched)
        assert str(e.value).startswith("ConfidenceCalibrator.fit: argument 'matched'") and words in str(e.value)
    with pytest.raises(ValueError, match=r"^ConfidenceCalibrator.fit: argument 'matched' has 3 rows but logit has 4"):
        calib.ConfidenceCalibrator(method="TS", scope="global").fit(logit, [0, 1, 1])
    with pytest.raises(ValueError, match=r"^ConfidenceCalibrator.fit: argument 'logit', row 2: logit is inf"):
        calib.ConfidenceCalibrator(method="TS", scope="global").fit([0, 1, np.inf, 0], [0, 1, 1, 0])


def rows_of(det, keep):
    return {name: None if getattr(det, name) is None else np.asarray(getattr(det, name))[keep]
            for name in ("sample", "label", "logit", "matched", "center_dist", "ego_dist",
                         "density", "mean", "var", "gt")}


def cli_fit_apply(cli, tmp_path, fit_rows, apply_rows, class_names, flags):
    """`calib fit` at the threshold 0 (every row) on fit_rows, then `calib
    apply` on apply_rows: what the estimator must reproduce."""
    calib.Detections(class_names=class_names, **fit_rows).save(tmp_path / "fit.h5")
    calib.Detections(class_names=class_names, **apply_rows).save(tmp_path / "apply.h5")
    cli.run("fit", "--data", tmp_path / "fit.h5", "--part", "all", "--thresholds", "0",
            *flags, "--out", tmp_path / "a.json", "--quiet")
    cli.run("apply", "--data", tmp_path / "apply.h5", "--artefact", tmp_path / "a.json",
            "--threshold", 0, "--out", tmp_path / "out.h5")
    return calib.read_detections(tmp_path / "out.h5")


@pytest.mark.parametrize("method,scope,search", [
    ("DA-PS", "classwise", None), ("TS", "global", None), ("IR", "classwise", None),
    ("DA-IR", "global", None),
    ("DA-IR", "global", {"da_ir_search": "full", "de_popsize": 6}),
    ("PS", "global", {"bounds": {"a": (0.2, 4), "b": (-2, 2)}, "de_mutation": (0.4, 0.9)})])
def test_confidences_equal_the_cli_on_the_same_rows(cli, golden, tmp_path, method, scope, search):
    det = calib.read_detections(golden / "val_f32.h5")
    score = 1 / (1 + np.exp(-det.logit))
    # The caller's choice of rows: the first 60 samples above 0.1 fit, the rest is predicted.
    fit_keep = (det.sample < np.sort(np.unique(det.sample))[60]) & (score >= 0.1)
    fit_rows, apply_rows = rows_of(det, fit_keep), rows_of(det, ~fit_keep)
    # Labels as the estimator names classes: "0", "1", ...
    names = [str(k) for k in range(int(fit_rows["label"].max()) + 1)]
    apply_keep = apply_rows["label"] < len(names)
    apply_rows = {k: v[apply_keep] for k, v in apply_rows.items()}
    # The search settings as the command line's flags.
    flags = {"da_ir_search": ["--da-ir-search", "full"], "de_popsize": ["--de-popsize", "6"],
             "bounds": ["--bounds", "a=0.2:4,b=-2:2"], "de_mutation": ["--de-mutation", "0.4,0.9"]}
    extra = [text for key in (search or {}) for text in flags[key]]
    # The DE settings set the de fitter; without them, the default (auto).
    fitter = "de" if search and any(key.startswith("de_") for key in search) else "auto"
    # IR and HB are fitted in closed form: the command line refuses --fitter for them.
    fitter_flags = [] if method in ("IR", "HB") else ["--fitter", fitter]
    want = cli_fit_apply(cli, tmp_path, fit_rows, apply_rows, names,
                         ["--task", "cls", "--method", method, "--scope", scope, *fitter_flags, *extra])
    est = calib.ConfidenceCalibrator(method=method, scope=scope, fitter=fitter, search=search).fit(
        fit_rows["logit"], fit_rows["matched"], label=fit_rows["label"],
        density=fit_rows["density"])
    got = est.predict_proba(apply_rows["logit"], label=apply_rows["label"],
                            density=apply_rows["density"])
    assert got.shape == (len(apply_rows["logit"]),)
    # The same bits: the same fit on the same doubles, and the same artefact
    # but for where its rows came from (a file there, arrays here).
    np.testing.assert_array_equal(got, want.score_calibrated)
    assert same_fits(est.artefact_.to_dict(), json.loads((tmp_path / "a.json").read_text()))
    # 0/1 labels as int, float or bool, as scikit-learn takes them: the same fit.
    for matched in (fit_rows["matched"].astype(np.int64), fit_rows["matched"].astype(np.float32),
                    fit_rows["matched"].astype(bool)):
        again = calib.ConfidenceCalibrator(method=method, scope=scope, fitter=fitter, search=search).fit(
            fit_rows["logit"], matched, label=fit_rows["label"], density=fit_rows["density"])
        assert same_fits(again.artefact_.to_dict(), est.artefact_.to_dict())


@pytest.mark.parametrize("method,scope", [("DA-TS", "classwise"), ("Depth", "global"),
                                          ("TS", "global")])
def test_variances_equal_the_cli_on_the_same_rows(cli, golden, tmp_path, method, scope):
    det = calib.read_detections(golden / "val_f64.h5")
    tp = det.matched == 1
    first = det.sample < np.sort(np.unique(det.sample))[50]
    fit_rows, apply_rows = rows_of(det, tp & first), rows_of(det, ~first)
    names = det.class_names
    want = cli_fit_apply(cli, tmp_path, fit_rows, apply_rows, names,
                         ["--task", "reg", "--method", method, "--scope", scope])
    est = calib.VarianceCalibrator(method=method, scope=scope, class_names=names).fit(
        fit_rows["mean"], fit_rows["var"], fit_rows["gt"], label=fit_rows["label"],
        density=fit_rows["density"], ego_dist=fit_rows["ego_dist"])
    got = est.transform(apply_rows["var"], label=apply_rows["label"],
                        density=apply_rows["density"], ego_dist=apply_rows["ego_dist"])
    assert got.shape == (len(apply_rows["var"]), 7)
    np.testing.assert_array_equal(got, want.var_calibrated)
    assert same_fits(est.artefact_.to_dict(), json.loads((tmp_path / "a.json").read_text()))
    # With the file's class names, the estimator's artefact is one the CLI applies.
    est.artefact_.save(tmp_path / "est.json")
    cli.run("apply", "--data", tmp_path / "apply.h5", "--artefact", tmp_path / "est.json",
            "--threshold", 0, "--out", tmp_path / "est.h5")
    np.testing.assert_array_equal(calib.read_detections(tmp_path / "est.h5").var_calibrated, got)


def test_density_is_standardised_with_the_rows_statistics():
    """density given = z_dens computed by hand, per class, with the rows'
    mean and population standard deviation (DESIGN sections 4 and 10)."""
    rng = np.random.default_rng(3)
    n = 3000
    label = rng.integers(0, 2, n)
    density = rng.uniform(0.2, 0.9, n) - 0.1 * label
    logit = rng.normal(0.5, 2, n)
    z = np.empty(n)
    for c in (0, 1):
        q = density[label == c]
        z[label == c] = (q - q.mean()) / q.std()
    truth = 1 / (1 + np.exp(-(0.7 * logit * (1 + 0.2 * np.tanh(1.2 * z)))))
    matched = rng.uniform(size=n) < truth
    by_density = calib.ConfidenceCalibrator(method="DA-TS", scope="classwise").fit(
        logit, matched, label=label, density=density)
    by_z = calib.ConfidenceCalibrator(method="DA-TS", scope="classwise").fit(
        logit, matched, label=label, z_dens=z)
    new_logit = rng.normal(0, 2, 500)
    new_label = rng.integers(0, 2, 500)
    new_density = rng.uniform(0.1, 0.9, 500)
    new_z = np.empty(500)
    for c in (0, 1):
        q = density[label == c]
        new_z[new_label == c] = (new_density[new_label == c] - q.mean()) / q.std()
    a = by_density.predict_proba(new_logit, label=new_label, density=new_density)
    b = by_z.predict_proba(new_logit, label=new_label, z_dens=new_z)
    assert np.max(np.abs(a - b)) <= 1e-6
    # The statistics are those of the rows (population std), recorded in the artefact.
    stats = by_density.artefact_.to_dict()["fits"][0]["density"]
    for c in (0, 1):
        q = density[label == c]
        assert stats[str(c)]["mu"] == pytest.approx(q.mean(), rel=1e-12)
        assert stats[str(c)]["sigma"] == pytest.approx(q.std(), rel=1e-12)


def nll(m, y):
    return float(np.mean(np.logaddexp(0, m) - y * m))


def phi(x, gamma=0.2):
    return 1 + gamma * np.tanh(x)


def maps(method, p, logit, z):
    if method == "TS":
        return logit / p[0]
    if method == "PS":
        return p[0] * logit + p[1]
    if method == "DA-TS":
        return logit / (p[0] * phi(p[1] * z))
    return p[0] * logit * phi(p[2] * z) + p[1] * phi(p[3] * z)


def fitted_params(est, method):
    names = {"TS": ["T"], "PS": ["a", "b"], "DA-TS": ["T", "s_T"], "DA-PS": ["a", "b", "s_a", "s_b"]}
    params = est.artefact_.to_dict()["fits"][0]["global"]["params"]
    return [params[n] for n in names[method]]


@pytest.mark.parametrize("method", ["TS", "PS", "DA-TS", "DA-PS"])
def test_parametric_fits_reach_the_scipy_optima(golden, method):
    fixture = json.loads((golden / "parametric_optima.json").read_text())
    for case in fixture["cases"]:
        logit, z, y = (np.array(case[k], dtype=float) for k in ("logit", "z", "y"))
        best = case["optima"][method]
        est = calib.ConfidenceCalibrator(method=method, scope="global", gamma=fixture["gamma"])
        est.fit(logit, y.astype(int), z_dens=z)
        params = fitted_params(est, method)
        got = nll(maps(method, params, logit, z), y)
        # The same NLL as scipy's L-BFGS-B + Newton optimum, within the
        # optimiser's tolerance; parameters as pinned by that NLL.
        assert got == pytest.approx(best["nll"], rel=1e-9), case["name"]
        lam = min(best["hessian_eigenvalues"])
        slack = np.sqrt(2 * max(got - best["nll"], 1e-12) / lam) + 1e-5
        np.testing.assert_allclose(params, best["params"], atol=slack, rtol=0)
        # The estimator's outputs are the map at those parameters.
        p = est.predict_proba(logit, z_dens=z)
        np.testing.assert_allclose(p, 1 / (1 + np.exp(-maps(method, params, logit, z))),
                                   rtol=1e-12, atol=1e-15)


def logit_of(p):
    """A logit whose sigmoid is p (0 and 1 through logits that round to them).
    A query outside [0, 1] is clipped: IR clips outside the fitted range anyway."""
    p = np.clip(np.asarray(p, dtype=float), 0.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log(p) - np.log1p(-p)
    return np.clip(out, -800.0, 40.0)


def test_isotonic_equals_scikit_learn(golden):
    fixture = json.loads((golden / "isotonic_cases.json").read_text())
    for case in fixture["cases"]:
        x, y, query = (np.array(case[k], dtype=float) for k in ("x", "y", "query"))
        est = calib.ConfidenceCalibrator(method="IR", scope="global").fit(logit_of(x),
                                                                          y.astype(int))
        got = est.predict_proba(logit_of(query))
        # scikit-learn's IsotonicRegression(out_of_bounds="clip", y_min=0,
        # y_max=1) on the same data; the logit round trip moves x by an ulp.
        np.testing.assert_allclose(got, case["expected"], atol=1e-12, rtol=0, err_msg=case["name"])


def test_fits_exactly_the_rows_given():
    """No threshold: rows with a tiny score take part (a threshold of 0.05
    would drop them and change the fit)."""
    rng = np.random.default_rng(5)
    logit = np.concatenate([rng.normal(1, 1, 400), np.full(400, -6.0)])
    matched = np.concatenate([rng.uniform(size=400) < 0.7, np.ones(400, bool)])
    est = calib.ConfidenceCalibrator(method="PS", scope="global").fit(logit, matched)
    assert est.artefact_.to_dict()["fits"][0]["n"] == 800
    high = calib.ConfidenceCalibrator(method="PS", scope="global").fit(logit[:400], matched[:400])
    assert est.predict_proba([-6.0])[0] > 0.5 > high.predict_proba([-6.0])[0]


def test_variance_ts_with_gaussian_nll_has_the_closed_form_optimum():
    """TS under the Gaussian NLL: sum of log(v/T)/2 + r^2 T/(2v) is least at
    T = 1 / mean(r^2 / v), for each output separately (worked out by hand)."""
    rng = np.random.default_rng(0)
    n = 2000
    mean = rng.normal(0, 5, (n, 7))
    var = rng.uniform(0.1, 1, (n, 7))
    var[:, 6] = rng.uniform(50, 200, n)
    spread = np.array([2.0, 2.0, 1.5, 1.0, 0.5, 0.8])  # true sigma / predicted sigma
    gt = mean.copy()
    gt[:, :6] += rng.normal(0, 1, (n, 6)) * np.sqrt(var[:, :6]) * spread
    gt[:, 6] += rng.normal(0, 1, n) / np.sqrt(var[:, 6])
    est = calib.VarianceCalibrator(method="TS", scope="global", fitter="ceres",
                                   objective="gaussian-nll").fit(mean, var, gt)
    params = est.artefact_.to_dict()["fits"][0]["global"]["params"]
    r = gt - mean
    want = 1 / np.mean(r[:, :6] ** 2 / var[:, :6], axis=0)
    got = [params[name]["T"] for name in ("x", "y", "z", "l", "w", "h")]
    np.testing.assert_allclose(got, want, rtol=1e-8)
    np.testing.assert_allclose(est.transform(var)[:, :6], var[:, :6] / got, rtol=1e-15)
