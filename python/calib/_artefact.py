"""Artefact: a fitted calibrator over a threshold grid (DESIGN section 8)."""

import copy
import os

from . import _calib
from ._detections import as_detections


class Artefact:
    """A fitted calibrator: one method, scope, gamma and task over a grid.

    It is held as its JSON document, the same as the artefact file
    `calib fit` writes; `to_dict()` returns that document, `save` writes the
    file that `calib apply`, `calib evaluate --artefact`, `calib export` and
    the C++ runtime read.
    """

    __slots__ = ("_h", "_doc", "path")

    def __init__(self, document, source="artefact"):
        """An artefact from its JSON document (a dict, e.g. json.load of a
        file). Raises ValueError, naming `source` and the member, when the
        document is not a valid artefact."""
        self._h = _calib.Artefact.from_document(document, str(source))
        self._doc = self._h.document()
        self.path = None

    @classmethod
    def _wrap(cls, handle, path=None):
        out = cls.__new__(cls)
        out._h = handle
        out._doc = handle.document()
        out.path = path
        return out

    @classmethod
    def load(cls, path):
        """Reads an artefact file. FileNotFoundError when there is none;
        ValueError when it is not a valid artefact (or a newer schema)."""
        path = os.fspath(path)
        return cls._wrap(_calib.Artefact.read(path), path)

    def save(self, path):
        """Writes the artefact file atomically (temporary file, then rename)."""
        path = os.fspath(path)
        self._h.write(path)
        self.path = path

    def to_dict(self):
        """The JSON document (a fresh copy: changing it does not change the artefact)."""
        return copy.deepcopy(self._doc)

    def apply(self, detections, threshold):
        """Calibrated outputs of every row of `detections` under the fit at
        `threshold` (one of the artefact's grid), as `calib apply` computes
        them: a classification artefact gives confidences [N], a regression
        artefact variances [N, 7] (kappa in column 6, numpy order 'F').
        The arrays take over calib's buffers (no copy)."""
        det = as_detections(detections)
        return self._h.apply(det._h, float(threshold), self.path or "artefact")

    def to_onnx(self, path, threshold=None, precision="float32", append_to=None, connect=None):
        """Writes the fit at `threshold` (None: the artefact's only fit) as an
        ONNX model (opset 13, standard operators), what `calib export --format
        onnx` writes: inputs `logit` [N] float32 (classification) or `var`
        [N, 7] float32 (regression), and `label` [N] int64, `density` or
        `z_dens` [N], `ego_dist` [N] where the fit reads them; output `score`
        [N] or `var_calibrated` [N, 7] float32. `precision="float64"` computes
        in double inside the graph (onnxruntime; TensorRT has no float64).
        With `append_to` (a detector's .onnx) the calibrator is grafted onto
        that model, `connect` ({"logit": "scores", ...}) naming the tensor that
        feeds each input; the model's outputs are kept and the calibrated one
        added. Written atomically. ValueError for a bad threshold, precision
        or connection (the command line's messages); FileNotFoundError where
        `append_to` does not exist. Returns `path`."""
        path = os.fspath(path)
        if connect is not None and not isinstance(connect, dict):
            raise ValueError("connect: expected a dict {calibrator input: model tensor}, e.g. {'logit': 'scores'}")
        self._h.write_onnx(path, None if threshold is None else float(threshold), str(precision),
                           None if append_to is None else os.fspath(append_to),
                           {str(k): str(v) for k, v in (connect or {}).items()}, self.path or "artefact")
        return path

    # Pickled as its document (a fitted estimator pickles with it).
    def __getstate__(self):
        return {"document": self._doc, "path": self.path}

    def __setstate__(self, state):
        self._h = _calib.Artefact.from_document(state["document"], state["path"] or "artefact")
        self._doc = self._h.document()
        self.path = state["path"]

    task = property(lambda self: self._doc["task"], doc='"classification" or "regression".')
    method = property(lambda self: self._doc["method"])
    scope = property(lambda self: self._doc["scope"])
    gamma = property(lambda self: self._doc["gamma"])
    class_names = property(lambda self: list(self._doc["class_names"]))
    thresholds = property(lambda self: list(self._h.thresholds),
                          doc="The threshold grid the artefact was fitted over.")

    def __repr__(self):
        where = f" from {self.path!r}" if self.path else ""
        return (f"calib.Artefact({self.task} {self.method} {self.scope}, gamma {self.gamma}, "
                f"{len(self.thresholds)} thresholds{where})")
