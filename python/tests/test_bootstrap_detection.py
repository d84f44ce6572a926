"""calib.evaluate(bootstrap=...) on detections that keep their ground truth:
the mAP and NDS of every resample, their intervals and the paired
comparisons equal the nuScenes devkit's on the resampled frames written out
as distinct samples (tests/golden/bootstrap/detection/, made by
make_detection_bootstrap_golden.py), to 1e-12."""

import json
import pathlib

import numpy as np
import pytest

import calib

DET = pathlib.Path(__file__).resolve().parents[2] / "tests" / "golden" / "bootstrap" / "detection"
FIGURES = ("mean_ap", "nd_score")


def close(got, want, what):
    assert got is not None and abs(got - want) <= 1e-12, f"{what}: calib {got}, devkit {want}"


@pytest.fixture(scope="module")
def cases():
    return json.loads((DET / "detection_cases.json").read_text())["cases"]


def evaluate_case(case, artefacts, **extra):
    det = calib.read_nuscenes(DET / case["results"], DET / case["gt"])
    return calib.evaluate(det, part="all", thresholds=case["thresholds"], artefacts=artefacts, curves=False,
                          bootstrap=np.array(case["resamples"]), confidence=case["confidence"], **extra)


def check_detection(got, want, what):
    for figure in FIGURES:
        close(got[figure], want["point"][figure], f"{what} {figure}")
        assert len(got["replicates"][figure]) == len(want["replicates"][figure])
        for r, value in enumerate(want["replicates"][figure]):
            close(got["replicates"][figure][r], value, f"{what} {figure} resample {r}")
        lo, hi = got["intervals"][figure]
        close(lo, want["intervals"][figure][0], f"{what} {figure} interval lo")
        close(hi, want["intervals"][figure][1], f"{what} {figure} interval hi")


@pytest.mark.parametrize("name", ["random_small", "random_medium", "random_medium_rounded",
                                  "zero_scores_quaternions"])
def test_resampled_detection_quality_is_the_devkits_on_the_copies(cases, name):
    case = next(c for c in cases if c["name"] == name)
    detector, artefact = case["evaluations"]
    # The detector alone, then with the artefact (whose document is the
    # artefact's evaluation, with the comparisons against the detector).
    plain = evaluate_case(case, [], replicates=True)
    assert plain["bootstrap"]["replicates"] == len(case["resamples"])
    check_detection(plain["detection"], detector, f"{name} {detector['label']}")
    doc = evaluate_case(case, [str(DET / case["artefact"])], replicates=True)
    check_detection(doc["detection"], artefact, f"{name} {artefact['label']}")
    pairs = {c["metric"]: c for c in doc["comparisons"] if c["metric"] in FIGURES}
    assert len(pairs) == len(case["comparisons"])
    for want in case["comparisons"]:
        got = pairs[want["metric"]]
        what = f"{name} {want['metric']} comparison"
        close(got["difference"], want["difference"], what)
        close(got["interval"][0], want["interval"][0], what + " lo")
        close(got["interval"][1], want["interval"][1], what + " hi")
        close(got["share_a_better"], want["share_a_better"], what + " share")


def test_drawn_resamples_give_the_same_bits_again(cases):
    case = next(c for c in cases if c["name"] == "random_medium")
    det = calib.read_nuscenes(DET / case["results"], DET / case["gt"])
    a = calib.evaluate(det, part="all", thresholds=case["thresholds"], curves=False, bootstrap=40,
                       bootstrap_seed=5)
    b = calib.evaluate(det, part="all", thresholds=case["thresholds"], curves=False, bootstrap=40,
                       bootstrap_seed=5)
    assert a["detection"]["intervals"] == b["detection"]["intervals"]
    lo, hi = a["detection"]["intervals"]["mean_ap"]
    assert lo < a["detection"]["mean_ap"] < hi
