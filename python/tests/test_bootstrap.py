"""calib.evaluate(bootstrap=...): the numpy reference's resamples fed through
the Python API give its figures on every resample, its intervals and its
comparisons (tests/golden/bootstrap/, to 1e-12); drawn resamples give the
command line's document to the last bit; bad arguments are refused."""

import json
import math

import numpy as np
import pytest

import calib

BOOT = __import__("pathlib").Path(__file__).resolve().parents[2] / "tests" / "golden" / "bootstrap"
METRICS = ["dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"]


def close(got, want, what):
    if want is None:
        assert got is None, what
    else:
        assert got is not None and abs(got - want) <= 1e-12, f"{what}: calib {got}, reference {want}"


def close_interval(got, want, what):
    if want is None:
        assert got is None, what
    else:
        assert got is not None, what
        close(got[0], want[0], what + " lo")
        close(got[1], want[1], what + " hi")


@pytest.fixture(scope="module")
def cases():
    return json.loads((BOOT / "bootstrap_cases.json").read_text())["cases"]


def evaluate_case(case, **extra):
    artefacts = [str(BOOT / e["artefact"]) for e in case["evaluations"] if e["artefact"]]
    doc = calib.evaluate(BOOT / "boot.h5", part=case["part"], calib_fraction=case["calib_fraction"],
                         thresholds=case["thresholds"], mca_variant=case["mca_variant"], artefacts=artefacts,
                         curves=False, bootstrap=np.array(case["resamples"]), confidence=case["confidence"],
                         **extra)
    # One object per evaluation, the detector's first.
    return doc, (doc["results"] if "results" in doc else [doc])


@pytest.mark.parametrize("name", ["test_part", "sparse_all"])
def test_given_resamples_give_the_references_figures(cases, name):
    case = next(c for c in cases if c["name"] == name)
    doc, results = evaluate_case(case, replicates=True)
    assert len(results) == len(case["evaluations"])
    for got, want in zip(results, case["evaluations"]):
        assert got["label"] == want["label"]
        for m, metric in enumerate(METRICS):
            for r, values in enumerate(want["replicates"]["headline"]):
                close(got["replicates"]["headline"][metric][r], values[m], f"{want['label']} {metric} resample {r}")
                for t, row in enumerate(want["replicates"]["per_threshold"][r]):
                    close(got["replicates"]["per_threshold"][t][metric][r], row[m],
                          f"{want['label']} {metric} resample {r} threshold {t}")
            close_interval(got["intervals"][metric], want["intervals"]["headline"][m], f"{want['label']} {metric}")
            for t, row in enumerate(want["intervals"]["per_threshold"]):
                close_interval(got["per_threshold"][t]["intervals"][metric], row[m],
                               f"{want['label']} {metric} threshold {t}")
    assert doc["bootstrap"] == {"replicates": len(case["resamples"]), "confidence": case["confidence"],
                                "interval": "percentile", "seed": None, "unit": "sample",
                                "frames": len(case["frames"]), "resamples": "given"}
    assert len(doc["comparisons"]) == len(case["comparisons"])
    for got, want in zip(doc["comparisons"], case["comparisons"]):
        assert (got["a"], got["b"], got["metric"]) == (want["a"], want["b"], want["metric"])
        close(got["difference"], want["difference"], "difference")
        close_interval(got["interval"], want["interval"], f"{want['a']} - {want['b']} {want['metric']}")
        assert got["share_a_better"] == want["share_a_better"]


def test_basic_intervals_are_the_references_reflected_about_the_figure(cases):
    case = next(c for c in cases if c["name"] == "test_part")
    doc, results = evaluate_case(case, interval="basic")
    assert doc["bootstrap"]["interval"] == "basic"
    for got, want in zip(results, case["evaluations"]):
        for m, metric in enumerate(METRICS):
            point, q = want["point"]["headline"][m], want["intervals"]["headline"][m]
            close_interval(got["intervals"][metric], None if q is None else [2 * point - q[1], 2 * point - q[0]],
                           f"{want['label']} {metric}")


def test_drawn_resamples_give_the_command_lines_document(cli):
    path = str(BOOT / "boot.h5")
    artefacts = [str(BOOT / "cls_ts.json"), str(BOOT / "cls_dats.json")]
    flags = [a for p in artefacts for a in ("--artefact", p)]
    want = cli.json("evaluate", "--data", path, "--part", "test", *flags, "--bootstrap", 64,
                    "--bootstrap-seed", 11, "--confidence", 0.8, "--interval", "basic", "--no-curves", "--json", "-")
    got = calib.evaluate(path, part="test", artefacts=artefacts, bootstrap=64, bootstrap_seed=11,
                         confidence=0.8, interval="basic", curves=False)
    # Equal text means equal bits of every float (repr round-trips).
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)
    assert {c["b"] for c in got["comparisons"]} == {"uncalibrated", "cls TS global"}
    lo, hi = got["intervals"]["dece"]
    assert lo <= hi and math.isfinite(lo)


@pytest.mark.parametrize("kwargs,message", [
    (dict(confidence=0.9), "--confidence does not apply here"),
    (dict(bootstrap_seed=1), "--bootstrap-seed does not apply here"),
    (dict(interval="basic"), "--interval does not apply here"),
    (dict(bootstrap=10, interval="bca"), "--interval"),
    (dict(replicates=True), "replicates=True does not apply here"),
    (dict(bootstrap=0), "--bootstrap: 0 must be an integer in [1, 100000]"),
    (dict(bootstrap=10, confidence=1.0), "--confidence: 1.0 must be a number in (0, 1)"),
    (dict(bootstrap=10, bootstrap_seed=-2), "--bootstrap-seed"),
    (dict(bootstrap=np.zeros((2, 120), dtype=np.int64), bootstrap_seed=3), "the resamples are given"),
    (dict(bootstrap=np.zeros((2, 5), dtype=np.int64)), "resample 0 draws 5 frames"),
    (dict(bootstrap=np.full((1, 120), 120)), "entry 0 is frame 120; frames are numbered 0 to 119"),
    (dict(bootstrap=np.zeros((2, 120))), "2-D integer array"),
])
def test_bad_bootstrap_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=__import__("re").escape(message)):
        calib.evaluate(BOOT / "boot.h5", **kwargs)
