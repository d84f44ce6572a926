"""calib: post-hoc uncertainty calibration of 3D object detectors, from Python.

The command line's operations on objects (DESIGN section 10):

- read_detections(path), Detections(...): the detections of one split.
- evaluate(det, ...): the document `calib evaluate --json` writes.
- fit(det, task=..., method=..., ...): an Artefact, as `calib fit` writes it;
  Artefact.load/save/to_dict/apply.
- ConfidenceCalibrator, VarianceCalibrator: scikit-learn-style estimators.

Errors: ValueError for bad data or arguments (FitError, a ValueError, when a
fit cannot succeed), FileNotFoundError / OSError for files, each with the
command line's message. See docs/python.md.
"""

from ._calib import FitError, __version__
from ._artefact import Artefact
from ._detections import Detections, read_detections
from ._estimators import ConfidenceCalibrator, VarianceCalibrator
from ._evaluate import evaluate, fit

__all__ = ["Artefact", "ConfidenceCalibrator", "Detections", "FitError", "VarianceCalibrator",
           "__version__", "evaluate", "fit", "read_detections"]
