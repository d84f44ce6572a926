"""scikit-learn-style calibrators on numpy arrays (DESIGN section 10).

An estimator fits on exactly the rows it is given: no threshold and no
calibration/test split (the caller chose the rows), and it standardises the
density per class with the statistics of those rows (population standard
deviation, as calib fit does). fit() hands the arrays to the library, which
fits one calibrator on them (the fit `calib fit --part all --thresholds 0`
makes of the same rows, to the bit) and keeps the artefact (`artefact_`),
so a fitted estimator can be saved and deployed like any artefact.
Parameters follow scikit-learn's convention: the constructor stores them as
given and checks nothing; fit() checks them through calib's settings table,
as the command line checks its flags (a parameter left at its default is no
request; one set to something else that the method, scope or fitter does not
use is refused, as the flag would be).
"""

import inspect

import numpy as np

from . import _calib
from ._artefact import Artefact
from ._detections import _integers, _numbers, _zero_one

# Without class_names the classes are 0..max(label): at most this many.
_MAX_IMPLICIT_CLASSES = 65536


class _Estimator:
    # The constructor parameters that are fit settings (the rest: class_names, search).
    _SETTINGS = ()

    @classmethod
    def _param_names(cls):
        signature = inspect.signature(cls.__init__)
        return [p for p in signature.parameters if p != "self"]

    def get_params(self, deep=True):
        """The constructor's arguments, as scikit-learn's get_params."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params):
        """Sets constructor arguments (scikit-learn's set_params); returns self."""
        valid = self._param_names()
        for name, value in params.items():
            if name not in valid:
                raise ValueError(f"{type(self).__name__}.set_params: invalid parameter {name!r}; "
                                 f"the parameters are {', '.join(valid)}")
            setattr(self, name, value)
        return self

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"calib.{type(self).__name__}({args})"

    def _owner(self, method):
        return f"{type(self).__name__}.{method}"

    def _settings(self):
        return {name: getattr(self, name) for name in self._SETTINGS}

    def _check_fitted(self):
        if getattr(self, "artefact_", None) is None:
            raise ValueError(f"this {type(self).__name__} is not fitted yet; call fit first")

    def _labels(self, owner, label, n, fitting):
        """Labels as int32, or class 0 for every row when there are none."""
        if label is None:
            if not fitting and self.n_classes_ > 1:
                raise ValueError(f"{owner}: argument 'label': this {type(self).__name__} was fitted "
                                 f"on {self.n_classes_} classes; pass the label of every row")
            return np.zeros(n, dtype=np.int32)
        label = _integers("label", label, np.int32,
                          lambda v: f"label {v} is outside the 32-bit class indices", owner=owner)
        if label.shape[0] != n:
            raise ValueError(f"{owner}: argument 'label' has {label.shape[0]} rows, not {n}; "
                             "give one label a row")
        return label

    def _class_names(self, owner, label):
        """The class_names given, else one name per class index, "0", "1",
        ...: as many as the largest label needs."""
        if self.class_names is not None:
            names = self.class_names
            return names.tolist() if isinstance(names, np.ndarray) else names
        n = int(label.max()) + 1 if label.size and label.max() >= 0 else 1
        if n > _MAX_IMPLICIT_CLASSES:
            row = int(np.argmax(label))
            raise ValueError(f"{owner}: argument 'label', row {row}: label {n - 1} would need {n} class "
                             f"names (the classes are 0..max(label), at most {_MAX_IMPLICIT_CLASSES}); "
                             "pass class_names")
        return [str(k) for k in range(n)]


def _rows_of(owner, first, n, **arrays):
    """Every array given has the rows of `first`."""
    for name, a in arrays.items():
        if a is not None and a.shape[0] != n:
            raise ValueError(f"{owner}: argument '{name}' has {a.shape[0]} rows but {first} has {n}; "
                             "give one row per detection")


def _optional(name, x, owner, box=False):
    return None if x is None else _numbers(name, x, box=box, owner=owner)


class ConfidenceCalibrator(_Estimator):
    """Calibrates detection confidences: fit(logit, matched), predict_proba(logit).

    method: TS, PS, IR, HB, DA-TS, DA-PS, DA-IR, Beta (DESIGN section 6).
    scope: "global" or "classwise" (a class with fewer than
    min_class_samples rows uses the global map). gamma: phi_gamma gain of
    the density-aware methods. fitter: "auto" (default), "de", "nlopt"
    or "ceres". objective:
    "nll" or "brier". class_names: the names of the label values (None:
    "0", "1", ...); give your files' names to apply `artefact_` to them with
    the command line. search: None, or a dict of calib.fit's search settings
    (bounds, de_popsize, de_tol, ..., nlopt_algorithm, da_ir_search), e.g.
    {"de_popsize": 30, "da_ir_search": "full"}.
    """

    _SETTINGS = ("method", "scope", "gamma", "fitter", "seed", "objective", "min_class_samples",
                 "hb_bins", "threads")

    def __init__(self, method="DA-PS", scope="classwise", gamma=0.2, fitter="auto", seed=0,
                 objective="nll", min_class_samples=50, hb_bins=15, threads=0, class_names=None,
                 search=None):
        self.method = method
        self.scope = scope
        self.gamma = gamma
        self.fitter = fitter
        self.seed = seed
        self.objective = objective
        self.min_class_samples = min_class_samples
        self.hb_bins = hb_bins
        self.threads = threads
        self.class_names = class_names
        self.search = search

    def fit(self, logit, matched, label=None, density=None, z_dens=None):
        """Fits on every row. logit [N] (score = sigmoid(logit)), matched [N]
        (1 for a true positive: int, float or bool), label [N] class indices
        (None: one class), density [N] in [0, 1] (the density-aware methods),
        or z_dens [N], an already standardised density used as is. Returns self."""
        owner = self._owner("fit")
        logit = _numbers("logit", logit, box=False, owner=owner)
        n = logit.shape[0]
        matched = _zero_one("matched", matched, owner)
        label = self._labels(owner, label, n, fitting=True)
        density, z_dens = _optional("density", density, owner), _optional("z_dens", z_dens, owner)
        _rows_of(owner, "logit", n, matched=matched, density=density, z_dens=z_dens)
        names = self._class_names(owner, label)
        handle = _calib.fit_confidence(logit, matched, label, density, z_dens, names,
                                       self._settings(), self.search, owner)
        self.artefact_ = Artefact._wrap(handle)
        self.n_classes_ = len(self.artefact_.class_names)
        return self

    def predict_proba(self, logit, label=None, density=None, z_dens=None):
        """Calibrated confidences [N] (float64) of the rows given."""
        self._check_fitted()
        owner = self._owner("predict_proba")
        logit = _numbers("logit", logit, box=False, owner=owner)
        n = logit.shape[0]
        label = self._labels(owner, label, n, fitting=False)
        density, z_dens = _optional("density", density, owner), _optional("z_dens", z_dens, owner)
        _rows_of(owner, "logit", n, density=density, z_dens=z_dens)
        return _calib.apply_confidence(self.artefact_._h, logit, label, density, z_dens, owner)


class VarianceCalibrator(_Estimator):
    """Calibrates box variances: fit(mean, var, gt), transform(var).

    Every row given to fit is a true positive with its ground truth.
    method: Depth, TS, DA-TS (DESIGN section 6), fitted for each of the
    seven outputs (x y z l w h yaw; var column 6 is the yaw concentration
    kappa). objective: "mca" or "gaussian-nll". class_names and search: as
    for ConfidenceCalibrator.
    """

    _SETTINGS = ("method", "scope", "gamma", "fitter", "seed", "objective", "mca_variant",
                 "min_class_samples", "threads")

    def __init__(self, method="DA-TS", scope="classwise", gamma=0.3, fitter="auto", seed=0,
                 objective="mca", mca_variant="design", min_class_samples=50, threads=0,
                 class_names=None, search=None):
        self.method = method
        self.scope = scope
        self.gamma = gamma
        self.fitter = fitter
        self.seed = seed
        self.objective = objective
        self.mca_variant = mca_variant
        self.min_class_samples = min_class_samples
        self.threads = threads
        self.class_names = class_names
        self.search = search

    def fit(self, mean, var, gt, label=None, density=None, ego_dist=None, z_dens=None):
        """Fits on every row: mean, var, gt [N, 7]; label [N] (None: one
        class); density [N] in [0, 1] (DA-TS) or z_dens [N]; ego_dist [N]
        (Depth). Returns self."""
        owner = self._owner("fit")
        var = _numbers("var", var, box=True, owner=owner)
        n = var.shape[0]
        mean, gt = _numbers("mean", mean, box=True, owner=owner), _numbers("gt", gt, box=True, owner=owner)
        label = self._labels(owner, label, n, fitting=True)
        density, z_dens = _optional("density", density, owner), _optional("z_dens", z_dens, owner)
        ego_dist = _optional("ego_dist", ego_dist, owner)
        _rows_of(owner, "var", n, mean=mean, gt=gt, density=density, z_dens=z_dens, ego_dist=ego_dist)
        names = self._class_names(owner, label)
        handle = _calib.fit_variance(mean, var, gt, label, density, ego_dist, z_dens, names,
                                     self._settings(), self.search, owner)
        self.artefact_ = Artefact._wrap(handle)
        self.n_classes_ = len(self.artefact_.class_names)
        return self

    def transform(self, var, label=None, density=None, ego_dist=None, z_dens=None):
        """Calibrated variances [N, 7] (kappa in column 6) of the rows given."""
        self._check_fitted()
        owner = self._owner("transform")
        var = _numbers("var", var, box=True, owner=owner)
        n = var.shape[0]
        label = self._labels(owner, label, n, fitting=False)
        density, z_dens = _optional("density", density, owner), _optional("z_dens", z_dens, owner)
        ego_dist = _optional("ego_dist", ego_dist, owner)
        _rows_of(owner, "var", n, density=density, z_dens=z_dens, ego_dist=ego_dist)
        return _calib.apply_variance(self.artefact_._h, var, label, density, ego_dist, z_dens, owner)

    def fit_transform(self, mean, var, gt, label=None, density=None, ego_dist=None, z_dens=None):
        """fit, then transform of the same rows."""
        return self.fit(mean, var, gt, label, density, ego_dist, z_dens).transform(
            var, label, density, ego_dist, z_dens)
