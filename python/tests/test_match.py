"""calib.match and calib.read_nuscenes: the devkit's matching from Python,
against the devkit's own figures (tests/golden/nuscenes) and calib match."""

import json
import math

import numpy as np
import pytest

import calib

@pytest.fixture(scope="module")
def nuscenes(golden):
    return golden.parent / "nuscenes" / "data"


def _expected(nuscenes, name):
    return json.loads((nuscenes / f"{name}.expected.json").read_text())


def _close(actual, expected):
    if expected is None:
        return actual is None
    return actual is not None and abs(actual - expected) <= 1e-9


def _check_summary(detection, summary):
    assert _close(detection["mean_ap"], summary["mean_ap"])
    assert _close(detection["nd_score"], summary["nd_score"])
    for name, aps in summary["label_aps"].items():
        for key, value in aps.items():
            assert _close(detection["label_aps"][name][key], value), (name, key)
    for name, errors in summary["label_tp_errors"].items():
        for key, value in errors.items():
            assert _close(detection["label_tp_errors"][name][key], value), (name, key)
    for member in ("tp_errors", "tp_scores", "mean_dist_aps"):
        for key, value in summary[member].items():
            assert _close(detection[member][key], value), (member, key)


@pytest.mark.parametrize("name", ["random_medium", "barrier_cone", "class_range", "ties"])
def test_read_nuscenes_equals_the_devkit(nuscenes, name):
    expected = _expected(nuscenes, name)
    det = calib.read_nuscenes(nuscenes / f"{name}.results.json", nuscenes / f"{name}.gt.json")
    assert det.has_ground_truth
    # Every kept prediction is a row; its match at 2 m is the devkit's.
    kept = [p for p in expected["predictions"] if p["kept"]]
    assert len(det) == len(kept)
    for row, index in enumerate(det.prediction_index):
        m = expected["predictions"][index]["match"]["2.0"]
        assert bool(det.matched[row]) == (m is not None)
        if m is not None:
            assert abs(det.center_dist[row] - m["distance"]) <= 1e-9
    doc = calib.evaluate(det, curves=False)
    _check_summary(doc["detection"], expected["metrics_summary"])


def test_match_equals_the_command_line(nuscenes, cli, tmp_path):
    results, gt = nuscenes / "random_small.results.json", nuscenes / "random_small.gt.json"
    out = tmp_path / "m.h5"
    det = calib.match(results, gt, out=out)
    cli.run("match", "--pred", results, "--gt", gt, "--out", tmp_path / "cli.h5")
    from_cli = calib.read_detections(tmp_path / "cli.h5")
    assert from_cli.has_ground_truth
    for field in ("sample", "label", "logit", "matched", "prediction_index"):
        np.testing.assert_array_equal(getattr(det, field), getattr(from_cli, field))
    np.testing.assert_array_equal(det.center_dist, from_cli.center_dist)
    a = calib.evaluate(det, curves=False)
    b = cli.json("evaluate", "--data", tmp_path / "cli.h5", "--json", "-", "--no-curves")
    assert a["detection"] == b["detection"]
    assert a["metrics"] == b["metrics"]
    # The file written by match reads back with its ground truth.
    again = calib.read_detections(out)
    assert again.has_ground_truth
    assert calib.evaluate(again, curves=False)["detection"] == a["detection"]


def test_match_from_hdf5_with_class_range_none(nuscenes, tmp_path):
    expected = _expected(nuscenes, "class_range_none")
    det = calib.match(nuscenes / "class_range_none.results.json", nuscenes / "class_range_none.gt.json",
                      class_range="none", out=tmp_path / "json.h5")
    assert len(det) == len(expected["predictions"])
    _check_summary(calib.evaluate(det, curves=False)["detection"], expected["metrics_summary"])


def test_match_errors(nuscenes, tmp_path):
    results = nuscenes / "ties.results.json"
    with pytest.raises(ValueError, match="ground_truth"):
        calib.match(results)
    with pytest.raises(ValueError, match="class_range"):
        calib.match(results, nuscenes / "ties.gt.json", class_range="wide")
    with pytest.raises(ValueError, match="match_distance"):
        calib.match(results, nuscenes / "ties.gt.json", match_distance=0)
    with pytest.raises(FileNotFoundError):
        calib.match(tmp_path / "missing.json", nuscenes / "ties.gt.json")
    bad = tmp_path / "bad.results.json"
    bad.write_text(results.read_text().replace('"detection_name": "car"', '"detection_name": "tram"', 1))
    with pytest.raises(ValueError, match=r"sample 's-a', box 0, field 'detection_name'.*'tram'"):
        calib.match(bad, nuscenes / "ties.gt.json")


def test_detections_without_ground_truth_have_no_detection_member(golden):
    det = calib.read_detections(golden / "val_f64.h5")
    assert not det.has_ground_truth
    assert det.prediction_index is None
    assert "detection" not in calib.evaluate(det, curves=False)
