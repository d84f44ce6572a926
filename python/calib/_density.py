"""The query density of DESIGN section 13 on numpy arrays.

DensityEstimator fits one estimator per class on the query features of
matched training detections (gda, gmm or the paper's RealNVP flow), with the
priors N_c / N, the marginal log q(z) = logsumexp_c(log q_c(z) + log w_c)
and the per-class quantiles Q_0.001 and Q_0.999 that normalise it:
normalized = clip((log q(z) - Q_0.001) / (Q_0.999 - Q_0.001), 0, 1) with
the predicted class's quantiles. save() writes the model file `calib density
score` reads, load() reads one `calib density fit` wrote. See docs/density.md.
"""

import numpy as np

from . import _calib


def _features(x):
    """C-ordered float32 or float64 [N, D], without a copy where possible."""
    a = np.asarray(x)
    if a.dtype not in (np.float32, np.float64):
        if a.dtype.kind not in "iuf":
            raise ValueError(f"features: dtype {a.dtype} is not numeric; pass float32 or float64 "
                             "[N, D]")
        a = a.astype(np.float64)
    if a.ndim != 2:
        raise ValueError(f"features must be two-dimensional, [N, D]; got shape {a.shape}")
    return np.ascontiguousarray(a)


def _labels(label, n):
    if label is None:
        return np.zeros(n, dtype=np.int32)
    a = np.asarray(label)
    if a.ndim != 1 or a.shape[0] != n:
        raise ValueError(f"label must be one-dimensional with one entry per row ({n}); "
                         f"got shape {a.shape}")
    if a.size and a.dtype.kind not in "iu":
        raise ValueError(f"label: dtype {a.dtype} is not an integer type")
    if a.size and (a.min() < np.iinfo(np.int32).min or a.max() > np.iinfo(np.int32).max):
        raise ValueError("label: values out of the int32 range")
    return np.ascontiguousarray(a, dtype=np.int32)


def _setting_text(name, value):
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: {value!r} is a bool; give a number or a name")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return value
    raise ValueError(f"{name}: {value!r} is neither a number nor a name")


class DensityEstimator:
    """Per-class query density: fit(features, label), score_samples(features)
    (the marginal log q(z)), normalized(features, label) (in [0, 1]).

    estimator: "gda", "gmm" or "flow". n_components: the Gaussians per class
    of gmm (gda and flow take 1). seed: every random draw (k-means++, the
    flow's weights and shuffles). settings: the estimator's settings by
    name, as the command line's flags without "--" and with "_" for "-":
    min_class_samples, normalize; gda jitter_scope; gmm reg_covar, tol,
    max_iter, n_init; flow blocks, hidden, epochs, batch_size,
    learning_rate, log_scale, standardize. class_names: the names of the
    label values (None: "0", "1", ...). Parameters are checked at fit.
    """

    def __init__(self, estimator="gda", n_components=1, seed=0, class_names=None, **settings):
        self.estimator = estimator
        self.n_components = n_components
        self.seed = seed
        self.class_names = class_names
        self.settings = dict(settings)
        self.model_ = None

    def get_params(self, deep=True):
        return {"estimator": self.estimator, "n_components": self.n_components, "seed": self.seed,
                "class_names": self.class_names, **self.settings}

    def set_params(self, **params):
        for name, value in params.items():
            if name in ("estimator", "n_components", "seed", "class_names"):
                setattr(self, name, value)
            else:
                self.settings[name] = value
        return self

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"calib.DensityEstimator({args})"

    def _setting_pairs(self):
        pairs = [(name, _setting_text(name, value)) for name, value in self.settings.items()]
        if self.estimator == "gmm":
            pairs.append(("n_components", _setting_text("n_components", self.n_components)))
        elif not (isinstance(self.n_components, (int, np.integer)) and self.n_components == 1):
            raise ValueError(f"n_components: {self.n_components!r}; estimator {self.estimator!r} "
                             "has one component per class (use estimator='gmm' for more)")
        return pairs

    def fit(self, features, label=None):
        """Fits on every row: features [N, D] (float32 or float64), label [N]
        class indices (None: one class). Returns self."""
        x = _features(features)
        y = _labels(label, x.shape[0])
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"seed: {self.seed!r} is not an integer >= 0")
        names = [] if self.class_names is None else [str(n) for n in self.class_names]
        self.model_ = _calib.density_fit(x, y, str(self.estimator), int(self.seed),
                                         self._setting_pairs(), names)
        self._describe()
        return self

    def _describe(self):
        d = _calib.density_describe(self.model_)
        self.classes_ = list(d["class_names"])
        self.n_features_in_ = d["dims"]
        self.priors_ = np.exp([c["log_prior"] for c in d["classes"]])
        self.quantiles_ = np.array([c["quantiles"] for c in d["classes"]])
        self.fallback_ = [c["fallback"] == "pooled" for c in d["classes"]]
        self.fit_notes_ = [dict(c["notes"]) for c in d["classes"]]
        self.settings_ = dict(d["settings"])

    def _check_fitted(self):
        if self.model_ is None:
            raise ValueError("this DensityEstimator is not fitted yet; call fit or load")

    def score_samples(self, features):
        """The marginal log q(z) [N] (float64) of each row."""
        self._check_fitted()
        return _calib.density_score_samples(self.model_, _features(features))

    def class_log_densities(self, features):
        """log q_c(z) [N, C] of each row under each class."""
        self._check_fitted()
        return _calib.density_class_log_densities(self.model_, _features(features))

    def normalized(self, features, label=None):
        """Section 13's density [N] in [0, 1], normalised with each row's
        class quantiles (label None: class 0, for a one-class model)."""
        self._check_fitted()
        x = _features(features)
        if label is None and len(self.classes_) > 1:
            raise ValueError(f"label: this DensityEstimator has {len(self.classes_)} classes; "
                             "pass the label of every row")
        return _calib.density_normalized(self.model_, x, _labels(label, x.shape[0]))

    def save(self, path):
        """Writes the model file (HDF5) that `calib density score` reads."""
        self._check_fitted()
        _calib.density_save(self.model_, str(path))

    @classmethod
    def load(cls, path):
        """An estimator holding the model of a file `calib density fit` or
        save() wrote."""
        model = _calib.density_load(str(path))
        d = _calib.density_describe(model)
        settings = dict(d["settings"])
        n_components = settings.pop("n_components", 1)
        out = cls(estimator=d["estimator"], n_components=n_components, seed=d["seed"],
                  class_names=list(d["class_names"]), **settings)
        out.model_ = model
        out._describe()
        return out
