"""calib: post-hoc uncertainty calibration of 3D object detectors, from Python.

The command line's operations on objects (DESIGN section 10):

- read_detections(path), Detections(...): the detections of one split.
- match(predictions, ground_truth, ...), read_nuscenes(results, gt): raw
  predictions matched to ground truth as `calib match` does (DESIGN section 11).
- evaluate(det, ...): the document `calib evaluate --json` writes.
- fit(det, task=..., method=..., ...): an Artefact, as `calib fit` writes it;
  Artefact.load/save/to_dict/apply.
- ConfidenceCalibrator, VarianceCalibrator: scikit-learn-style estimators.
- DensityEstimator: the query density (gda, gmm, flow) of DESIGN section 13.

Errors: ValueError for bad data or arguments (FitError, a ValueError, when a
fit cannot succeed), FileNotFoundError / OSError for files, each with the
command line's message. See docs/python.md.
"""

try:
    import numpy  # noqa: F401  (every array in and out is a numpy array)
except ImportError as e:  # e.g. a pyenv interpreter beside Debian's python3-numpy
    import sys
    raise ImportError(f"calib needs numpy, and {sys.executable} has none: run calib with the "
                      "interpreter it was built for (by default Debian's /usr/bin/python3, "
                      "with python3-numpy) or install numpy for this one") from e

from ._calib import FitError, __version__
from ._artefact import Artefact
from ._density import DensityEstimator
from ._detections import Detections, read_detections
from ._estimators import ConfidenceCalibrator, VarianceCalibrator
from ._evaluate import evaluate, fit
from ._match import match, read_nuscenes

__all__ = ["Artefact", "ConfidenceCalibrator", "DensityEstimator", "Detections", "FitError", "VarianceCalibrator",
           "__version__", "evaluate", "fit", "match", "read_detections", "read_nuscenes"]
