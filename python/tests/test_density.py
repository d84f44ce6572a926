"""calib.DensityEstimator (DESIGN section 13): the model `calib density fit`
writes for the same rows, section 13 evaluated independently in numpy on
the estimator's class log-densities, the model file both ways, and
the errors."""

import h5py
import numpy as np
import pytest

import calib


def _clusters(n=600, d=5, classes=3, seed=0):
    rng = np.random.default_rng(seed)
    label = (np.arange(n) % classes).astype(np.int32)
    centres = rng.normal(size=(classes, d)) * 4
    x = (centres[label] + rng.normal(size=(n, d)) * (1 + label[:, None] * 0.5)).astype(np.float32)
    return x, label


def _logsumexp(v, axis):
    """scipy.special.logsumexp in numpy: the maximum, then the sum of exp(v - max)."""
    top = v.max(axis=axis, keepdims=True)
    return (np.log(np.exp(v - top).sum(axis=axis, keepdims=True)) + top).squeeze(axis)


def _write_features(path, x, label, names=None):
    with h5py.File(path, "w") as f:
        f["features/query"] = x
        f["features/label"] = label
        if names is not None:
            f.attrs["class_names"] = names


@pytest.mark.parametrize("estimator,settings", [
    ("gda", {}),
    ("gmm", {"n_components": 2, "seed": 3}),
    ("flow", {"blocks": 2, "epochs": 2, "hidden": 8, "seed": 1}),
])
def test_the_estimator_is_the_command_line_on_the_same_rows(cli, tmp_path, estimator, settings):
    x, label = _clusters()
    _write_features(tmp_path / "train.h5", x, label)
    flags = []
    for name, value in settings.items():
        flags += ["--" + name.replace("_", "-"), value]
    cli.run("density", "fit", "--features", tmp_path / "train.h5", "--estimator", estimator,
            "--out", tmp_path / "m.h5", "--quiet", *flags)
    ours = calib.DensityEstimator(estimator, **settings).fit(x, label)
    theirs = calib.DensityEstimator.load(tmp_path / "m.h5")
    assert theirs.estimator == estimator
    held = x[::7] + 0.25
    np.testing.assert_array_equal(ours.score_samples(held), theirs.score_samples(held))
    np.testing.assert_array_equal(ours.normalized(held, label[::7]), theirs.normalized(held, label[::7]))
    np.testing.assert_array_equal(ours.quantiles_, theirs.quantiles_)


def test_section_13_in_numpy():
    x, label = _clusters(seed=4)
    est = calib.DensityEstimator("gda").fit(x, label)
    log_q = est.class_log_densities(x)
    priors = np.bincount(label) / len(label)
    np.testing.assert_allclose(est.priors_, priors, rtol=1e-15)
    marginal = _logsumexp(log_q + np.log(priors), axis=1)
    np.testing.assert_allclose(est.score_samples(x), marginal, rtol=1e-12)
    for c in range(3):
        q = [np.quantile(marginal[label == c], 0.001), np.quantile(marginal[label == c], 0.999)]
        np.testing.assert_allclose(est.quantiles_[c], q, rtol=1e-12)
    held = x + np.float32(0.5)
    want = np.clip((est.score_samples(held) - est.quantiles_[label, 0])
                   / (est.quantiles_[label, 1] - est.quantiles_[label, 0]), 0, 1)
    np.testing.assert_allclose(est.normalized(held, label), want, rtol=0, atol=1e-12)
    # float64 features give the same model as their float32 values.
    again = calib.DensityEstimator("gda").fit(x.astype(np.float64), label)
    np.testing.assert_array_equal(again.score_samples(held), est.score_samples(held))


def test_a_saved_model_scores_a_detections_file(cli, tmp_path):
    x, label = _clusters(n=300, d=3, classes=1)
    est = calib.DensityEstimator("gda", class_names=["car"]).fit(x, label)
    est.save(tmp_path / "m.h5")
    rng = np.random.default_rng(1)
    n = 40
    q = (x[:n] + rng.normal(size=(n, 3)).astype(np.float32) * 0.1)
    with h5py.File(tmp_path / "dets.h5", "w") as f:
        f.attrs["schema"] = "calib.detections"
        f.attrs["schema_version"] = 1
        f.attrs["class_names"] = ["car"]
        g = f.create_group("detections")
        g["sample"] = np.arange(n, dtype=np.int64)
        g["label"] = np.zeros(n, dtype=np.int32)
        g["logit"] = rng.normal(size=n)
        g["matched"] = np.zeros(n, dtype=np.uint8)
        g["center_dist"] = np.full(n, np.nan)
        g["query"] = q
    cli.run("density", "score", "--model", tmp_path / "m.h5", "--data", tmp_path / "dets.h5",
            "--out", tmp_path / "out.h5")
    with h5py.File(tmp_path / "out.h5", "r") as f:
        written = f["detections/density"][:]
    np.testing.assert_array_equal(written, est.normalized(q, np.zeros(n, dtype=np.int32)))


def test_errors_name_the_keyword_the_row_and_the_rule(tmp_path):
    x, label = _clusters()
    with pytest.raises(ValueError, match="n_components: 2; estimator 'gda' has one component"):
        calib.DensityEstimator("gda", n_components=2).fit(x, label)
    with pytest.raises(ValueError, match="bogus: estimator 'gda' has no such setting"):
        calib.DensityEstimator("gda", bogus=1).fit(x, label)
    with pytest.raises(ValueError, match=r"learning_rate: 0 is not a number in \(0, 10\]"):
        calib.DensityEstimator("flow", learning_rate=0.0).fit(x, label)
    with pytest.raises(ValueError, match="'knn' is unknown"):
        calib.DensityEstimator("knn").fit(x, label)
    bad = x.copy()
    bad[17, 2] = np.inf
    with pytest.raises(ValueError, match="features, row 17, column 2: the feature is inf"):
        calib.DensityEstimator("gda").fit(bad, label)
    wrong = label.copy()
    wrong[5] = -1
    with pytest.raises(ValueError, match="label, row 5: label -1 is outside"):
        calib.DensityEstimator("gda").fit(x, wrong)
    est = calib.DensityEstimator("gda").fit(x, label)
    with pytest.raises(ValueError, match="5 features but the density model was fitted on 5|the queries have 4 features"):
        est.score_samples(x[:, :4])
    with pytest.raises(ValueError, match="pass the label of every row"):
        est.normalized(x)
    with pytest.raises(ValueError, match="not fitted yet"):
        calib.DensityEstimator().score_samples(x)
    with pytest.raises(FileNotFoundError, match="cannot open the density model"):
        calib.DensityEstimator.load(tmp_path / "missing.h5")
    _write_features(tmp_path / "f.h5", x, label)
    with pytest.raises(ValueError, match="not a density model"):
        calib.DensityEstimator.load(tmp_path / "f.h5")
    # A class with too few rows falls back to the fit on every row, and says so.
    few = label.copy()
    few[few == 2] = 1
    few[:3] = 2
    small = calib.DensityEstimator("gda").fit(x, few)
    assert small.fallback_ == [False, False, True]
