"""scikit-learn-style calibrators on numpy arrays (DESIGN section 10).

An estimator fits on exactly the rows it is given: no threshold and no
calibration/test split (the caller chose the rows), and it standardises the
density per class with the statistics of those rows (population standard
deviation, as calib fit does). Underneath, fit() runs calib's fit at the
single threshold 0, which keeps every row, and keeps the artefact
(`artefact_`), so a fitted estimator can be saved and deployed like any
artefact. Parameters follow scikit-learn's convention: the constructor
stores them as given and checks nothing; fit() checks them.
"""

import inspect

import numpy as np

from ._detections import Detections
from ._evaluate import SEARCH_SETTINGS
from ._evaluate import fit as _fit

# sigmoid(logit) >= 0 holds for every finite logit: the threshold that keeps all rows.
_EVERY_ROW = 0.0


class _Estimator:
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

    def _check_fitted(self):
        if getattr(self, "artefact_", None) is None:
            raise ValueError(f"this {type(self).__name__} is not fitted yet; call fit first")

    def _labels(self, label, n, fitting):
        """Labels as given, or class 0 for every row when there are none."""
        if label is None:
            if not fitting and self.n_classes_ > 1:
                raise ValueError(f"label: this {type(self).__name__} was fitted on "
                                 f"{self.n_classes_} classes; pass the label of every row")
            return np.zeros(n, dtype=np.int32)
        return label

    def _fit_on(self, task, det, **settings):
        """calib fit on every row of `det` (threshold 0, part all)."""
        search = {} if self.search is None else dict(self.search)
        unknown = sorted(set(search) - set(SEARCH_SETTINGS))
        if unknown:
            raise ValueError(f"{type(self).__name__}: search has {', '.join(map(repr, unknown))}; "
                             f"its keys are {', '.join(SEARCH_SETTINGS)}")
        self.artefact_ = _fit(det, task=task, method=self.method, scope=self.scope,
                              thresholds=[_EVERY_ROW], gamma=self.gamma, fitter=self.fitter,
                              objective=self.objective, seed=self.seed, part="all",
                              min_class_samples=self.min_class_samples, threads=self.threads,
                              **settings, **search)
        self.n_classes_ = len(det.class_names)
        return self

    def _class_names(self, label):
        """The class_names given, else one name per class index, "0", "1",
        ...: as many as the largest label needs."""
        if self.class_names is not None:
            return list(self.class_names)
        a = np.asarray(label)
        if a.dtype.kind in "iu" and a.size and a.max() >= 0:
            n = int(a.max()) + 1
        else:
            n = 1  # invalid labels are reported by Detections, naming the row
        return [str(k) for k in range(n)]


class ConfidenceCalibrator(_Estimator):
    """Calibrates detection confidences: fit(logit, matched), predict_proba(logit).

    method: TS, PS, IR, HB, DA-TS, DA-PS, DA-IR (DESIGN section 6). scope:
    "global" or "classwise" (a class with fewer than min_class_samples rows
    uses the global map). gamma: phi_gamma gain of the density-aware methods.
    fitter: "auto" (default), "de", "nlopt" or "ceres". objective: "nll" or "brier".
    class_names: the names of the label values (None: "0", "1", ...); give
    your files' names to apply `artefact_` to them with the command line.
    search: None, or a dict of calib.fit's search settings (bounds,
    de_popsize, de_tol, ..., nlopt_algorithm, da_ir_search), e.g.
    {"de_popsize": 30, "da_ir_search": "full"}.
    """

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

    def _rows(self, logit, matched, label, density, z_dens, class_names):
        logit = np.asarray(logit)
        n = logit.shape[0] if logit.ndim else 0
        return Detections(sample=np.zeros(n, dtype=np.int64), label=label, logit=logit,
                          matched=np.zeros(n, dtype=np.uint8) if matched is None else matched,
                          center_dist=np.zeros(n), density=density, z_dens=z_dens,
                          class_names=class_names)

    def fit(self, logit, matched, label=None, density=None, z_dens=None):
        """Fits on every row. logit [N] (score = sigmoid(logit)), matched [N]
        (1 for a true positive), label [N] class indices (None: one class),
        density [N] in [0, 1] (the density-aware methods), or z_dens [N],
        an already standardised density used as is. Returns self."""
        n = np.asarray(logit).shape[0] if np.ndim(logit) else 0
        label = self._labels(label, n, fitting=True)
        names = self._class_names(label)
        det = self._rows(logit, matched, label, density, z_dens, names)
        return self._fit_on("cls", det, hb_bins=self.hb_bins)

    def predict_proba(self, logit, label=None, density=None, z_dens=None):
        """Calibrated confidences [N] (float64) of the rows given."""
        self._check_fitted()
        n = np.asarray(logit).shape[0] if np.ndim(logit) else 0
        det = self._rows(logit, None, self._labels(label, n, fitting=False), density, z_dens,
                         self.artefact_.class_names)
        return self.artefact_.apply(det, _EVERY_ROW)


class VarianceCalibrator(_Estimator):
    """Calibrates box variances: fit(mean, var, gt), transform(var).

    Every row given to fit is a true positive with its ground truth.
    method: Depth, TS, DA-TS (DESIGN section 6), fitted for each of the
    seven outputs (x y z l w h yaw; var column 6 is the yaw concentration
    kappa). objective: "mca" or "gaussian-nll". class_names and search: as
    for ConfidenceCalibrator.
    """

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

    @staticmethod
    def _rows(var, label, density, ego_dist, z_dens, class_names, mean=None, gt=None):
        var = np.asarray(var)
        n = var.shape[0] if var.ndim else 0
        return Detections(sample=np.zeros(n, dtype=np.int64), label=label,
                          logit=np.zeros(n), matched=np.ones(n, dtype=np.uint8),
                          center_dist=np.zeros(n), mean=mean, var=var, gt=gt,
                          density=density, ego_dist=ego_dist, z_dens=z_dens,
                          class_names=class_names)

    def fit(self, mean, var, gt, label=None, density=None, ego_dist=None, z_dens=None):
        """Fits on every row: mean, var, gt [N, 7]; label [N] (None: one
        class); density [N] in [0, 1] (DA-TS) or z_dens [N]; ego_dist [N]
        (Depth). Returns self."""
        n = np.asarray(var).shape[0] if np.ndim(var) else 0
        label = self._labels(label, n, fitting=True)
        names = self._class_names(label)
        det = self._rows(var, label, density, ego_dist, z_dens, names, mean=mean, gt=gt)
        return self._fit_on("reg", det, mca_variant=self.mca_variant)

    def transform(self, var, label=None, density=None, ego_dist=None, z_dens=None):
        """Calibrated variances [N, 7] (kappa in column 6) of the rows given."""
        self._check_fitted()
        n = np.asarray(var).shape[0] if np.ndim(var) else 0
        det = self._rows(var, self._labels(label, n, fitting=False), density, ego_dist, z_dens,
                         self.artefact_.class_names)
        return self.artefact_.apply(det, _EVERY_ROW)

    def fit_transform(self, mean, var, gt, label=None, density=None, ego_dist=None, z_dens=None):
        """fit, then transform of the same rows."""
        return self.fit(mean, var, gt, label, density, ego_dist, z_dens).transform(
            var, label, density, ego_dist, z_dens)
