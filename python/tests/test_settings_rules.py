"""One set of rules for the command line and Python (issues 30 and 31).

Table-driven over calib's fit settings (calib._calib.fit_settings(), the
table the library checks): for every setting, values just outside its
range, of the wrong kind or unknown go to `calib fit` as flag text and to
calib.fit as Python values, and both refuse them with the same message, but
for the setting's own spelling (--de-popsize on the command line,
de_popsize in Python). A setting the fit does not use is refused alike.
Then what only Python can be given: bools, strings and None where numbers
are wanted, numpy scalars of every dtype, ints beyond 64 bits, and the
estimators' parameters, which pass through the same table.
"""

import math

import numpy as np
import pytest

import calib

from conftest import as_keywords

TABLE = {s["name"]: s for s in calib._calib.fit_settings()}

# Fits that use each setting: the first of these the command line accepts
# the setting in is the context its bad values are tried in.
CONTEXTS = [
    dict(task="cls", method="TS", scope="global"),
    dict(task="cls", method="TS", scope="global", fitter="de"),
    dict(task="cls", method="TS", scope="classwise"),
    dict(task="cls", method="DA-TS", scope="global"),
    dict(task="cls", method="HB", scope="global"),
    dict(task="cls", method="DA-IR", scope="global"),
    dict(task="cls", method="TS", scope="global", fitter="nlopt"),
    dict(task="reg", method="TS", scope="global"),
]
# A good value of the settings without a default.
GOOD = {"gamma": "0.3", "objective": "nll", "bounds": "T=0.5:2", "nlopt-maxeval": "100"}


def flags_of(context):
    return [text for key, value in context.items() for text in (f"--{key}", value)]


def cli_fit(cli, context, extra):
    """calib fit on an absent file: exit 3 means every setting was accepted."""
    return cli.run("fit", "--data", "absent-for-settings.h5", "--out", "never.json",
                   *flags_of(context), *extra, expect=None)


@pytest.fixture(scope="module")
def tiny():
    """Ten detections: enough to be valid, too few to fit above 0.999 (a fit
    that gets past the settings fails with FitError, not ValueError)."""
    n = 10
    return calib.Detections(sample=np.arange(n), label=np.zeros(n, np.int32), logit=np.zeros(n),
                            matched=np.ones(n, np.uint8), center_dist=np.zeros(n),
                            density=np.full(n, 0.5), mean=np.zeros((n, 7)), var=np.ones((n, 7)),
                            gt=np.zeros((n, 7)), ego_dist=np.ones(n), class_names=["car"])


@pytest.fixture(scope="module")
def contexts(cli):
    """The context each setting is used in (the first the CLI accepts it in)."""
    out = {}
    for name, s in TABLE.items():
        if s["group"] == "target":
            out[name] = CONTEXTS[0]
            continue
        good = GOOD.get(name, s["default"])
        for context in CONTEXTS:
            done = cli_fit(cli, context, [s["flag"], good])
            if done.returncode == 3:
                out[name] = context
                break
        assert name in out, f"no context accepts {s['flag']} {good}"
    return out


def python_error(tiny, context, keyword, value):
    """calib.fit's refusal of keyword=value in `context` (never FitError)."""
    kwargs = dict(context)
    kwargs[keyword] = value
    if keyword != "thresholds":
        kwargs.setdefault("thresholds", "0.999")
    with pytest.raises(ValueError) as e:
        calib.fit(tiny, **kwargs)
    assert not isinstance(e.value, calib.FitError), str(e.value)
    return str(e.value)


def bad_values(s):
    """(Python value, the same value as flag text) pairs, from the table."""
    kind = s["kind"]
    if kind in ("integer", "seed"):
        lo, hi = int(s["lo"]), int(s["hi"])
        return [(lo - 1, str(lo - 1)), (hi + 1, str(hi + 1)), (1.5, "1.5"), (True, "True"),
                (10 ** 30, str(10 ** 30))]
    if kind == "real":
        lo, hi = s["lo"], s["hi"]
        out = [math.nan, -1e300, lo if s["lo_open"] else lo - 0.5]
        out.append((hi if s["hi_open"] else hi + 0.5) if math.isfinite(hi) else math.inf)
        # The flag's text is what Python's repr writes ('-1e+300', '0.0', 'nan').
        return [(v, repr(v)) for v in out]
    if kind == "choice":
        return [("bogus", "bogus"), ("", None)]  # an empty flag value is the command line's own rule
    return {"thresholds": [("0.3:0.1:0.1", "0.3:0.1:0.1"), ("1.5", "1.5"), ([0.3, 0.1], "0.3,0.1")],
            "bounds": [("T=2:1", "T=2:1"), ({"T": (2, 1)}, "T=2:1"), ("X=1:2", "X=1:2")],
            "de-mutation": [("3", "3"), ((0.9, 0.5), "0.9,0.5"), (0, "0")]}[s["name"]]


@pytest.mark.parametrize("name", sorted(TABLE))
def test_the_same_bad_value_gets_the_same_refusal(cli, tiny, contexts, name):
    s = TABLE[name]
    context = contexts[name]
    for value, text in bad_values(s):
        if text is None:
            continue
        done = cli_fit(cli, {k: v for k, v in context.items() if k != s["keyword"]}, [s["flag"], text])
        assert done.returncode == 2, (s["flag"], text, done.stderr)
        message = done.stderr.strip()
        assert message.startswith("calib: "), message
        message = message[len("calib: "):].splitlines()[0]
        kwargs = {k: v for k, v in context.items() if k != s["keyword"]}
        assert python_error(tiny, kwargs, s["keyword"], value) == as_keywords(message), (s["flag"], text)


@pytest.mark.parametrize("context,keyword,value", [
    (dict(task="cls", method="TS", scope="global"), "hb_bins", 20),
    (dict(task="cls", method="TS", scope="global"), "gamma", 0.3),
    (dict(task="cls", method="DA-IR", scope="global"), "gamma", 0.3),
    (dict(task="cls", method="TS", scope="global"), "min_class_samples", 10),
    (dict(task="cls", method="TS", scope="global", fitter="nlopt"), "de_popsize", 20),
    (dict(task="cls", method="TS", scope="global", fitter="ceres"), "threads", 2),
    (dict(task="cls", method="TS", scope="global"), "nlopt_maxeval", 100),
    (dict(task="cls", method="IR", scope="global"), "fitter", "nlopt"),
    (dict(task="cls", method="HB", scope="global"), "de_tol", 0.1),
    (dict(task="cls", method="IR", scope="global"), "bounds", {"T": (1, 2)}),
    (dict(task="reg", method="TS", scope="global"), "bounds", "T=1:2"),
    (dict(task="cls", method="TS", scope="global"), "mca_variant", "design"),
    (dict(task="reg", method="TS", scope="global", objective="gaussian-nll", fitter="ceres"), "mca_variant", "design"),
    (dict(task="cls", method="TS", scope="global"), "da_ir_search", "full"),
    (dict(task="reg", method="DA-TS", scope="global"), "hb_bins", 20),
])
def test_a_setting_the_fit_does_not_use_is_refused_alike(cli, tiny, context, keyword, value):
    text = {dict: "T=1:2"}.get(type(value), str(value))
    done = cli_fit(cli, context, [f"--{keyword.replace('_', '-')}", text])
    assert done.returncode == 2 and "does not apply here" in done.stderr, done.stderr
    message = done.stderr.strip()[len("calib: "):]
    assert python_error(tiny, context, keyword, value) == as_keywords(message)


# The DE route, whose settings most of these tests give (auto, the default, takes none).
TS = dict(task="cls", method="TS", scope="global", fitter="de")


def test_python_values_the_command_line_cannot_be_given(tiny):
    # A str, None, a list or a complex where a number is wanted: the keyword and the type.
    for keyword, value, words in [("de_popsize", "15", "de_popsize: expected an integer, got str '15'"),
                                  ("de_tol", "0.1", "de_tol: expected a number (int or float), got str '0.1'"),
                                  ("seed", [1], "seed: expected an integer, got list [1]"),
                                  ("de_recombination", 0.5j, "de_recombination: expected a number (int or float), got complex 0.5j"),
                                  ("fitter", 3, "fitter: expected text, got int 3"),
                                  ("de_popsize", np.array([15]), "de_popsize: expected an integer, got numpy.ndarray"),
                                  ("thresholds", {"a": 1}, "thresholds: expected GRID text, a number or a sequence of numbers, got dict")]:
        assert python_error(tiny, TS, keyword, value).startswith(words), keyword
    # A bool is no number: the command line's words for the text True.
    assert python_error(tiny, TS, "threads", False) == "threads: 'False' must be an integer in [0, 1024]"
    assert python_error(tiny, TS, "de_tol", np.bool_(True)) == "de_tol: 'True' must be a number in [0, inf)"
    # Text that is not UTF-8 (a lone surrogate, as os.fsdecode makes of such bytes).
    assert "is not valid UTF-8 text" in python_error(tiny, TS, "fitter", "de\udcff")
    # A calib_fraction of 0 or 1 empties a part: refused as on the command line.
    for fraction in (0, 1, 0.0, 1.0):
        assert python_error(tiny, TS, "calib_fraction", fraction).startswith(
            f"calib_fraction: '{fraction!r}' must be a number in (0, 1)")


@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16,
                                   np.uint32, np.uint64, np.float16, np.float32, np.float64,
                                   np.longdouble])
def test_numpy_scalars_are_the_numbers_they_hold(tiny, dtype):
    """numpy scalars of every numeric dtype are accepted as their values
    (the fit then fails for want of rows, after the settings passed)."""
    integer = np.issubdtype(dtype, np.integer)
    kwargs = dict(TS, thresholds="0.999", de_recombination=dtype(1), de_tol=dtype(0))
    if integer:
        kwargs.update(de_popsize=dtype(20), seed=dtype(5), de_maxiter=dtype(3))
    with pytest.raises(calib.FitError, match="no calibration detection"):
        calib.fit(tiny, **kwargs)
    if not integer:
        # A float for an integer setting is refused with its value, even 20.0.
        assert python_error(tiny, TS, "de_popsize", dtype(20)) == "de_popsize: '20.0' must be an integer in [1, 10000]"


def test_detections_arguments_follow_the_readers_rules():
    n = 3
    base = dict(sample=np.arange(n), label=np.zeros(n, np.int32), logit=np.zeros(n),
                matched=np.zeros(n, np.uint8), center_dist=np.zeros(n), class_names=["car"])
    for changes, words in [(dict(class_names=None), "Detections: argument 'class_names': expected a list of str"),
                           (dict(class_names=["car", ""]), "Detections: argument 'class_names' entry 1 is empty"),
                           (dict(class_names="car"), "Detections: argument 'class_names': expected a list of str"),
                           (dict(class_names=["car", 3]), "Detections: argument 'class_names'[1]: expected a str, got int"),
                           (dict(split="val\udcff"), "Detections: argument 'split': 'val\\udcff' is not valid UTF-8"),
                           (dict(split=3), "Detections: argument 'split': expected a str, got int"),
                           (dict(severity=True), "Detections: argument 'severity': expected an int, got bool"),
                           (dict(severity=1.5), "Detections: argument 'severity': expected an int, got float"),
                           (dict(severity=2 ** 70), "Detections: argument 'severity': 1180591620717411303424 is outside")]:
        with pytest.raises(ValueError) as e:
            calib.Detections(**{**base, **changes})
        assert str(e.value).startswith(words), str(e.value)
    assert calib.Detections(**{**base, "severity": np.int8(2)}).severity == 2


def test_estimator_parameters_pass_through_the_same_table(cli, golden, tmp_path):
    logit, matched = np.array([0.1, 2.0, -1.0, 0.5]), np.array([0, 1, 0, 1])
    path = str(golden / "val_f64.h5")
    # Out of range: the command line's message with the keyword's name.
    message = cli.error("fit", "--data", path, "--task", "cls", "--method", "HB", "--scope", "global",
                        "--hb-bins", 0, "--out", tmp_path / "x.json", expect=2)
    with pytest.raises(ValueError) as e:
        calib.ConfidenceCalibrator(method="HB", scope="global", hb_bins=0).fit(logit, matched)
    assert str(e.value) == as_keywords(message)
    # A parameter left at its default is no request; one set otherwise that the
    # method does not use is refused as the flag is.
    calib.ConfidenceCalibrator(method="TS", scope="global").fit(logit, matched)
    message = cli.error("fit", "--data", path, "--task", "cls", "--method", "TS", "--scope", "global",
                        "--hb-bins", 20, "--out", tmp_path / "x.json", expect=2)
    with pytest.raises(ValueError) as e:
        calib.ConfidenceCalibrator(method="TS", scope="global", hb_bins=20).fit(logit, matched)
    assert str(e.value) == as_keywords(message)
    for params, words in [(dict(seed=-1), "seed: '-1' must be an integer in [0, 18446744073709551615]"),
                          (dict(threads=True, fitter="de"), "threads: 'True' must be an integer in [0, 1024]"),
                          (dict(min_class_samples=10 ** 10), "min_class_samples: '10000000000' must be an integer"),
                          (dict(gamma=float("inf"), method="DA-TS"), "gamma: 'inf' must be a number in [0, 1)"),
                          (dict(fitter="adam"), "fitter: 'adam' is not one of auto, de, nlopt, ceres"),
                          (dict(class_names=["a", "a"]), "ConfidenceCalibrator.fit: argument 'class_names' entries 0 and 1")]:
        est = calib.ConfidenceCalibrator(**{"method": "TS", "scope": "global", **params})
        with pytest.raises(ValueError) as e:
            est.fit(logit, matched, z_dens=np.zeros(4) if params.get("method") == "DA-TS" else None)
        assert str(e.value).startswith(words), str(e.value)
    with pytest.raises(ValueError, match=r"^VarianceCalibrator.fit: search has 'popsize'; its keys are bounds, de_strategy"):
        calib.VarianceCalibrator(scope="global", search={"popsize": 3}).fit(np.zeros((4, 7)), np.ones((4, 7)),
                                                                            np.zeros((4, 7)))
