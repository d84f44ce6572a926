"""Detections: the rows of one split, validated as calib's reader validates a file."""

import os

import numpy as np

from . import _calib

_ROW_FIELDS = ("sample", "label", "logit", "matched", "center_dist", "ego_dist", "density",
               "z_dens", "score_calibrated")
_BOX_FIELDS = ("mean", "var", "gt", "var_calibrated")


def _array(name, x, owner):
    """np.asarray(x), as a ValueError naming the argument where numpy cannot
    make one array of it (ragged lists, objects)."""
    try:
        return np.asarray(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{owner}: argument '{name}' is not an array of numbers ({e})") from None


def _numbers(name, x, box, owner="Detections"):
    """x as float64 (a copy only where it is not float64 already)."""
    a = _array(name, x, owner)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{owner}: argument '{name}' must hold numbers; got dtype {a.dtype}")
    if box and (a.ndim != 2 or a.shape[1] != 7):
        raise ValueError(f"{owner}: argument '{name}' must have shape [N, 7] "
                         f"(x, y, z, l, w, h, yaw); got shape {list(a.shape)}")
    if not box and a.ndim != 1:
        raise ValueError(f"{owner}: argument '{name}' must be one-dimensional, [N]; "
                         f"got shape {list(a.shape)}")
    return a.astype(np.float64, copy=False)


def _integers(name, x, dtype, rule, allow_bool=False, owner="Detections"):
    """x as `dtype`, refusing values that the cast would change (the
    library then checks the rules of DESIGN section 3 on what is left)."""
    a = _array(name, x, owner)
    if a.dtype.kind not in ("iub" if allow_bool else "iu"):
        raise ValueError(f"{owner}: argument '{name}' must hold integers; got dtype {a.dtype}")
    if a.ndim != 1:
        raise ValueError(f"{owner}: argument '{name}' must be one-dimensional, [N]; "
                         f"got shape {list(a.shape)}")
    if a.dtype.kind != "b" and a.size:
        info = np.iinfo(dtype)
        outside = np.flatnonzero((a < info.min) | (a > info.max))
        if outside.size:
            row = int(outside[0])
            raise ValueError(f"{owner}: argument '{name}', row {row}: {rule(int(a[row]))}")
    return a.astype(dtype, copy=False)


def _zero_one(name, x, owner):
    """0/1 labels given as int, float or bool (as scikit-learn takes them),
    as uint8; any other value is refused naming the row."""
    a = _array(name, x, owner)
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{owner}: argument '{name}' must hold 0/1 labels as int, float or bool; "
                         f"got dtype {a.dtype}")
    if a.ndim != 1:
        raise ValueError(f"{owner}: argument '{name}' must be one-dimensional, [N]; "
                         f"got shape {list(a.shape)}")
    if a.dtype.kind != "b":
        bad = np.flatnonzero((a != 0) & (a != 1))
        if bad.size:
            row = int(bad[0])
            raise ValueError(f"{owner}: argument '{name}', row {row}: {name} is {a[row].item()!r}; "
                             "it must be 0 or 1 (int, float or bool)")
    return a.astype(np.uint8)


class Detections:
    """The detections of one split (DESIGN section 3), validated.

    Build them from numpy arrays (one row per detection) or read a file with
    calib.read_detections. Construction checks every rule the file reader
    checks and raises ValueError with the reader's words, naming the
    argument and the row.

    Memory: the arrays are copied once into calib's own storage (float64,
    and column-major for the [N, 7] boxes), so later changes to your arrays
    cannot undo the validation. Every attribute is a read-only numpy view of
    that storage: reading one never copies.
    """

    __slots__ = ("_h",)

    def __init__(self, *, sample, label, logit, matched, center_dist, class_names,
                 ego_dist=None, density=None, z_dens=None, mean=None, var=None, gt=None,
                 score_calibrated=None, var_calibrated=None, split="", corruption="",
                 severity=None):
        # class_names, split, corruption and severity are checked by the
        # library as the reader checks a file's attributes.
        if isinstance(class_names, np.ndarray):
            class_names = class_names.tolist()
        num_classes = len(class_names) if isinstance(class_names, (list, tuple)) else 0
        optional = {}
        for name, value in (("ego_dist", ego_dist), ("density", density), ("z_dens", z_dens),
                            ("score_calibrated", score_calibrated)):
            optional[name] = None if value is None else _numbers(name, value, box=False)
        for name, value in (("mean", mean), ("var", var), ("gt", gt),
                            ("var_calibrated", var_calibrated)):
            optional[name] = None if value is None else _numbers(name, value, box=True)
        self._h = _calib.Detections.from_arrays(
            class_names=class_names,
            sample=_integers("sample", sample, np.int64,
                             lambda v: f"sample is {v}; it must fit a signed 64-bit integer"),
            label=_integers("label", label, np.int32,
                            lambda v: f"label {v} is outside [0, {num_classes}), "
                                      "the range of class_names"),
            logit=_numbers("logit", logit, box=False),
            matched=_integers("matched", matched, np.uint8,
                              lambda v: f"matched is {v}; it must be 0 or 1", allow_bool=True),
            center_dist=_numbers("center_dist", center_dist, box=False),
            split=split, corruption=corruption, severity=severity, **optional)

    @classmethod
    def _wrap(cls, handle):
        out = cls.__new__(cls)
        out._h = handle
        return out

    def save(self, path, float32=False):
        """Writes the detections as a schema-1 HDF5 file, atomically
        (float64 datasets; float32=True stores floats as a detector cache would)."""
        self._h.write(os.fspath(path), bool(float32))

    def __len__(self):
        return self._h.size

    def __repr__(self):
        if not hasattr(self, "_h"):
            return "calib.Detections(<not constructed>)"
        where = f" from {self._h.path!r}" if self._h.path else ""
        present = [f for f in _ROW_FIELDS[5:] + _BOX_FIELDS if getattr(self._h, f) is not None]
        return (f"calib.Detections({len(self)} rows, {len(self.class_names)} classes{where}; "
                f"optional: {', '.join(present) or 'none'})")

    path = property(lambda self: self._h.path, doc="The file read, or None for arrays.")
    sha256 = property(lambda self: self._h.sha256 or None,
                      doc="SHA-256 of the file when it was read, or None for arrays.")
    class_names = property(lambda self: list(self._h.class_names), doc="Class index -> name.")
    split = property(lambda self: self._h.split)
    corruption = property(lambda self: self._h.corruption)
    severity = property(lambda self: self._h.severity)
    prediction_index = property(lambda self: self._h.prediction_index,
                                doc="Each row's raw prediction (calib match), or None.")
    has_ground_truth = property(lambda self: self._h.has_ground_truth,
                                doc="Whether the ground truth is kept (detection quality can be measured).")


def _view(name):
    return property(lambda self: getattr(self._h, name),
                    doc=f"/detections/{name} as a read-only numpy view (None when absent).")


for _name in _ROW_FIELDS + _BOX_FIELDS:
    setattr(Detections, _name, _view(_name))
del _name


def read_detections(path, ground_truth=None, query=None):
    """Reads and validates detections, the way every command reads --data:
    a detections file (DESIGN section 3), or raw predictions (a
    calib.predictions file, or a nuScenes results JSON with `ground_truth`,
    the devkit's EvalBoxes JSON, and `query` for its query_index rows)
    matched on the fly with section 11's defaults (calib.match for other
    settings). Raw predictions keep their ground truth, so calib.evaluate
    reports detection quality; `sha256` is then the source's digest.

    Raises FileNotFoundError when there is no such file and ValueError, with
    calib validate's message (file, dataset, row, rule), when it breaks the schema.
    """
    def given(p):
        return "" if p is None else os.fspath(p)

    return Detections._wrap(_calib.Detections.read(os.fspath(path), given(ground_truth), given(query)))


def as_detections(data, what="detections"):
    """Detections, or a path to read them from."""
    if isinstance(data, Detections):
        return data
    if isinstance(data, (str, os.PathLike)):
        return read_detections(data)
    raise ValueError(f"{what}: expected calib.Detections or a file path; got {type(data).__name__}")
