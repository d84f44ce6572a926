"""evaluate and fit: `calib evaluate --json` and `calib fit` on objects.

Every setting goes to calib's settings table as it is given (the table
checks types, ranges and applicability, as it checks the command line's
flags), so the keywords' refusals and messages are the flags' with the
keyword's name.
"""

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


def evaluate(detections, part="all", thresholds=None, calib_fraction=0.4, mca_variant="design",
             artefacts=(), curves=True):
    """What `calib evaluate --json -` prints, as a dict (the same members
    and, for the same file and settings, the same numbers to the last bit).

    detections: calib.Detections or a file path. part: "calib", "test" or
    "all". thresholds: GRID text, a number or a list; None means the first
    artefact's grid, else 0.05:0.60:0.05. artefacts: calib.Artefact objects
    or artefact file paths, each applied at every threshold (the result is
    then the first artefact's, with `results` holding all when there are
    several). curves=False leaves out reliability bins and coverage curves
    (`--no-curves`). part, thresholds, calib_fraction and mca_variant are
    checked as `calib fit` checks them (ValueError naming the keyword).
    """
    det = as_detections(detections)
    named = _artefact_handles(artefacts)
    if not isinstance(curves, (bool, np.bool_)):
        raise ValueError(f"curves: expected a bool, got {type(curves).__name__} {curves!r}")
    return _calib.evaluate(det._h, part=part, thresholds=thresholds, calib_fraction=calib_fraction,
                           mca_variant=mca_variant, artefacts=named, keep_curves=bool(curves))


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
