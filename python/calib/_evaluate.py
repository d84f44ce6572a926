"""evaluate and fit: `calib evaluate --json` and `calib fit` on objects."""

import numbers
import os

import numpy as np

from . import _calib
from ._artefact import Artefact
from ._detections import as_detections


def _grid_text(thresholds, what="thresholds"):
    """GRID text ("0.3", "0.1,0.3", "0.05:0.60:0.05") from a string, a number
    or a sequence of numbers (written with repr, which keeps every bit)."""
    if thresholds is None or isinstance(thresholds, str):
        return thresholds
    if isinstance(thresholds, numbers.Real):
        return repr(float(thresholds))
    try:
        values = [float(t) for t in thresholds]
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected GRID text, a number or a sequence of numbers; "
                         f"got {thresholds!r}") from None
    return ",".join(repr(v) for v in values)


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
    {metric: [B values, None where undefined]}).
    """
    det = as_detections(detections)
    named = []
    for k, a in enumerate(artefacts):
        if isinstance(a, (str, os.PathLike)):
            a = Artefact.load(a)
        elif not isinstance(a, Artefact):
            raise ValueError(f"artefacts[{k}]: expected calib.Artefact or a file path; "
                             f"got {type(a).__name__}")
        named.append((a._h, a.path or f"in-memory artefact {k + 1}"))
    resamples, draws, confidence, interval, seed = _bootstrap_arguments(bootstrap, confidence, interval,
                                                                        bootstrap_seed, replicates)
    return _calib.evaluate(det._h, part=str(part), thresholds=_grid_text(thresholds),
                           calib_fraction=float(calib_fraction), mca_variant=str(mca_variant),
                           artefacts=named, keep_curves=bool(curves),
                           detection_fit=None if detection_fit is None else float(detection_fit),
                           bootstrap=resamples, draws=draws, confidence=confidence, interval=interval,
                           seed=seed, replicates=bool(replicates))


_TASKS = {"cls": "cls", "classification": "cls", "reg": "reg", "regression": "reg"}


def _non_negative_int(value, name):
    if isinstance(value, bool) or int(value) != value or value < 0:
        raise ValueError(f"--{name}: {value!r} must be a non-negative integer")
    return int(value)


# The keywords of calib.fit that are `calib fit` flags of the same name
# (underscores for dashes), passed as the flags' text only when given.
SEARCH_SETTINGS = ("bounds", "de_strategy", "de_popsize", "de_mutation", "de_recombination",
                   "de_tol", "de_atol", "de_maxiter", "de_init", "de_updating", "de_polish",
                   "nlopt_algorithm", "nlopt_maxeval", "da_ir_search")


def _flag_text(name, value):
    """The command line's text of a search setting: numbers with repr (every
    bit kept), de_mutation also as a pair (lo, hi), bounds also as a dict
    {parameter: (lo, hi)}; anything else as str."""
    def number(v):
        # int() and float() first: numpy's scalars print their type in numpy 2.
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return str(v)
        return str(int(v)) if isinstance(v, numbers.Integral) else repr(float(v))
    if name == "bounds" and isinstance(value, dict):
        return ",".join(f"{k}={number(lo)}:{number(hi)}" for k, (lo, hi) in value.items())
    if name == "de_mutation" and isinstance(value, (tuple, list)):
        return ",".join(number(v) for v in value)
    return number(value)


def fit(detections, *, task, method, scope="global", thresholds="0.05:0.60:0.05", gamma=None,
        fitter="auto", objective=None, seed=0, part="calib", calib_fraction=0.4,
        min_class_samples=50, hb_bins=15, mca_variant="design", threads=0, bounds=None,
        de_strategy=None, de_popsize=None, de_mutation=None, de_recombination=None, de_tol=None,
        de_atol=None, de_maxiter=None, de_init=None, de_updating=None, de_polish=None,
        nlopt_algorithm=None, nlopt_maxeval=None, da_ir_search=None):
    """What `calib fit` writes, as a calib.Artefact: the same settings on the
    same file give the same artefact (all but the recorded wall times).

    task: "cls" or "reg". method: TS, PS, IR, HB, DA-TS, DA-PS, DA-IR (cls);
    Depth, TS, DA-TS (reg). gamma: None for 0.2 (cls) or 0.3 (reg).
    objective: None for nll (cls) or mca (reg); brier, gaussian-nll.
    The fit runs on `part` of the sequential split by sample.
    bounds ("T=0.1:10" or {"T": (0.1, 10)}), de_strategy, de_popsize,
    de_mutation (F or (lo, hi)), de_recombination, de_tol, de_atol,
    de_maxiter, de_init, de_updating, de_polish, nlopt_algorithm,
    nlopt_maxeval and da_ir_search are the `calib fit` flags of those names
    (docs/fitting.md), None for the flag's default; as there, one that the
    method or fitter does not use is refused. Raises ValueError for bad
    arguments or data and calib.FitError (a ValueError) when a fit cannot
    succeed.
    """
    arguments = locals()
    flags = [("--" + name.replace("_", "-"), _flag_text(name, arguments[name]))
             for name in SEARCH_SETTINGS if arguments[name] is not None]
    det = as_detections(detections)
    if task not in _TASKS:
        raise ValueError(f"--task: {task!r} must be cls or reg")
    handle = _calib.fit(
        det._h, task=_TASKS[task], method=str(method), scope=str(scope),
        thresholds=_grid_text(thresholds) or "0.05:0.60:0.05",
        gamma=None if gamma is None else float(gamma), fitter=str(fitter),
        objective="" if objective is None else str(objective),
        seed=_non_negative_int(seed, "seed"), part=str(part),
        calib_fraction=float(calib_fraction),
        min_class_samples=_non_negative_int(min_class_samples, "min-class-samples"),
        hb_bins=int(hb_bins), mca_variant=str(mca_variant),
        threads=_non_negative_int(threads, "threads"), flags=flags)
    return Artefact._wrap(handle)
