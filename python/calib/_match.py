"""match and read_nuscenes: `calib match` on files, returning Detections."""

import os

from . import _calib
from ._detections import Detections

_CLASS_RANGES = ("detection_cvpr_2019", "none")


def match(predictions, ground_truth=None, query=None, match_distance=2.0,
          class_range="detection_cvpr_2019", out=None):
    """Raw predictions matched to ground truth as `calib match` does (the
    nuScenes devkit's matching; DESIGN section 11), as Detections that keep
    the ground truth, so that calib.evaluate also reports detection quality.

    predictions: an HDF5 calib.predictions file or a nuScenes results JSON.
    ground_truth: a file holding /ground_truth, or the devkit's serialised
    EvalBoxes JSON; None takes the predictions file's own /ground_truth.
    query: the HDF5 file whose /query rows a results JSON's query_index keys
    name. match_distance: metres of the matched / center_dist / gt labels.
    class_range: "detection_cvpr_2019" (drop boxes beyond their class range)
    or "none". out: also write the detections file there (atomically).

    Raises ValueError (bad data or arguments, with calib match's message
    naming the file, sample or row, field and rule) or FileNotFoundError.
    """
    if class_range not in _CLASS_RANGES:
        raise ValueError(f"class_range: {class_range!r} is not a class-range setting; "
                         f"use one of {', '.join(_CLASS_RANGES)}")
    distance = float(match_distance)
    if not distance > 0 or distance == float("inf"):
        raise ValueError(f"match_distance: {match_distance!r} must be a positive number of metres")

    def path(p):
        return "" if p is None else os.fspath(p)

    return Detections._wrap(_calib.match(path(predictions), path(ground_truth), path(query), distance,
                                         class_range, path(out)))


def read_nuscenes(results, ground_truth, query=None, match_distance=2.0,
                  class_range="detection_cvpr_2019"):
    """The nuScenes JSON forms (a results file and the devkit's serialised
    ground truth) read and matched into Detections: calib.match for JSON."""
    return match(results, ground_truth, query=query, match_distance=match_distance,
                 class_range=class_range)
