"""evaluate and fit: `calib evaluate --json` and `calib fit` on objects.

Every setting goes to calib's settings table as it is given (the table
checks types, ranges and applicability, as it checks the command line's
flags), so the keywords' refusals and messages are the flags' with the
keyword's name.
"""

import numbers
import os

import numpy as np

from . import _calib
from ._artefact import Artefact
from ._detections import as_detections

# The keywords of the search settings (an estimator's `search`), from the table.
SEARCH_SETTINGS = tuple(s["keyword"] for s in _calib.fit_settings() if s["group"] == "search")


def _artefact_handles(artefacts):
    if isinstance(artefacts, (str, os.PathLike, Artefact)) or not hasattr(artefacts, "__iter__"):
        raise ValueError(f"artefacts: expected a sequence of calib.Artefact objects or file paths; "
                         f"got {type(artefacts).__name__}")
    named = []
    for k, a in enumerate(artefacts):
        if isinstance(a, (str, os.PathLike)):
            a = Artefact.load(a)
        elif not isinstance(a, Artefact):
            raise ValueError(f"artefacts[{k}]: expected calib.Artefact or a file path; "
                             f"got {type(a).__name__}")
        named.append((a._h, a.path or f"in-memory artefact {k + 1}"))
    return named


def _non_negative_int(value, name):
    if isinstance(value, bool) or int(value) != value or value < 0:
        raise ValueError(f"--{name}: {value!r} must be a non-negative integer")
    return int(value)


def _bootstrap_arguments(bootstrap, confidence, interval, bootstrap_seed, replicates):
    """(resamples, draws, confidence, interval, seed) for the extension,
    checked as the command line checks --bootstrap, --confidence, --interval
    and --bootstrap-seed."""
    if bootstrap is None:
        for name, value in (("confidence", confidence), ("interval", interval),
                            ("bootstrap-seed", bootstrap_seed)):
            if value is not None:
                raise ValueError(f"--{name} does not apply here: it needs --bootstrap, which is not given")
        if replicates:
            raise ValueError("replicates=True does not apply here: it needs bootstrap, which is not given")
        return 0, None, 0.95, "percentile", 0
    interval = "percentile" if interval is None else str(interval)
    if confidence is None:
        confidence = 0.95
    if isinstance(confidence, bool) or not isinstance(confidence, numbers.Real) or not 0 < confidence < 1:
        raise ValueError(f"--confidence: {confidence!r} must be a number in (0, 1)")
    if isinstance(bootstrap, numbers.Integral) and not isinstance(bootstrap, bool):
        if not 1 <= bootstrap <= 100000:
            raise ValueError(f"--bootstrap: {bootstrap!r} must be an integer in [1, 100000]")
        seed = _non_negative_int(0 if bootstrap_seed is None else bootstrap_seed, "bootstrap-seed")
        return int(bootstrap), None, float(confidence), interval, seed
    if bootstrap_seed is not None:
        raise ValueError("--bootstrap-seed does not apply here: the resamples are given, not drawn")
    draws = np.asarray(bootstrap)
    if draws.ndim != 2 or draws.shape[0] < 1 or not np.issubdtype(draws.dtype, np.integer):
        raise ValueError("bootstrap: expected the number of resamples, or resamples as a 2-D integer array "
                         f"[resamples, frames] of frame indices; got {type(bootstrap).__name__}"
                         + (f" of shape {draws.shape} and dtype {draws.dtype}" if hasattr(draws, "shape") else ""))
    return 0, draws.astype(np.int64).tolist(), float(confidence), interval, 0


def evaluate(detections, part="all", thresholds=None, calib_fraction=0.4, mca_variant="design",
             artefacts=(), curves=True, detection_fit=None, bootstrap=None, confidence=None,
             interval=None, bootstrap_seed=None, replicates=False):
    """What `calib evaluate --json -` prints, as a dict (the same members
    and, for the same file and settings, the same numbers to the last bit).

    detections: calib.Detections or a file path. part: "calib", "test" or
    "all". thresholds: GRID text, a number or a list; None means the first
    artefact's grid, else 0.05:0.60:0.05. artefacts: calib.Artefact objects
    or artefact file paths, each applied at every threshold (the result is
    then the first artefact's, with `results` holding all when there are
    several). curves=False leaves out reliability bins and coverage curves
    (`--no-curves`). Detections that keep their ground truth (a file written
    by `calib match`, or calib.match's result) also get the `detection`
    member (DESIGN section 12; per artefact too, its scores from its fit at
    `detection_fit`, by default the grid's lowest threshold).

    bootstrap: the number of resamples of the frames (`--bootstrap B`, with
    confidence, interval ("percentile" or "basic") and bootstrap_seed as
    `--confidence`, `--interval` and `--bootstrap-seed`):
    `intervals`, `comparisons` and `bootstrap` as DESIGN section 14 names
    them. Or the resamples themselves, a 2-D integer array [B, S] whose row
    r lists the S frames resample r draws (indices into the part's sorted
    distinct `sample` values), to feed calib another implementation's
    resamples. replicates=True adds to each evaluation's object every
    resample's figures (`replicates`: `headline` and `per_threshold`,
    {metric: [B values, None where undefined]}). part, thresholds,
    calib_fraction and mca_variant are checked as `calib fit` checks them
    (ValueError naming the keyword).
    """
    det = as_detections(detections)
    named = _artefact_handles(artefacts)
    if not isinstance(curves, (bool, np.bool_)):
        raise ValueError(f"curves: expected a bool, got {type(curves).__name__} {curves!r}")
    resamples, draws, confidence, interval, seed = _bootstrap_arguments(bootstrap, confidence, interval,
                                                                        bootstrap_seed, replicates)
    return _calib.evaluate(det._h, part=part, thresholds=thresholds, calib_fraction=calib_fraction,
                           mca_variant=mca_variant, artefacts=named, keep_curves=bool(curves),
                           detection_fit=None if detection_fit is None else float(detection_fit),
                           bootstrap=resamples, draws=draws, confidence=confidence, interval=interval,
                           seed=seed, replicates=bool(replicates))


_TASKS = {"classification": "cls", "regression": "reg"}


def fit(detections, *, task, method, scope="global", thresholds=None, gamma=None, fitter=None,
        objective=None, seed=None, part=None, calib_fraction=None, min_class_samples=None,
        hb_bins=None, mca_variant=None, threads=None, bounds=None, de_strategy=None,
        de_popsize=None, de_mutation=None, de_recombination=None, de_tol=None, de_atol=None,
        de_maxiter=None, de_init=None, de_updating=None, de_polish=None, nlopt_algorithm=None,
        nlopt_maxeval=None, da_ir_search=None):
    """What `calib fit` writes, as a calib.Artefact: the same settings on the
    same file give the same artefact (all but the recorded wall times).

    Every keyword is the `calib fit` flag of the same name (underscores for
    dashes, docs/fitting.md); None leaves it out, so the flag's default
    applies (`calib._calib.fit_settings()` lists them). task: "cls" or "reg"
    (or "classification", "regression"). method: TS, PS, IR, HB, DA-TS,
    DA-PS, DA-IR, Beta (cls); Depth, TS, DA-TS (reg). thresholds: GRID text,
    a number or a sequence of numbers. bounds: "T=0.1:10" or {"T": (0.1, 10)};
    de_mutation: F, "lo,hi" or a pair. As on the command line, a value out of
    range is refused, and so is a setting the task, method, scope or fitter
    does not use (e.g. hb_bins with TS). Raises ValueError for bad arguments
    or data and calib.FitError (a ValueError) when a fit cannot succeed.
    """
    settings = {name: value for name, value in locals().items() if name != "detections"}
    det = as_detections(detections)
    if isinstance(task, str):
        settings["task"] = _TASKS.get(task, task)
    return Artefact._wrap(_calib.fit(det._h, **settings))
