"""calib.evaluate against `calib evaluate --json -` on the same file: the same
document to the last bit; and against the independent reference's figures."""

import json

import pytest

import calib

from conftest import as_keywords


@pytest.mark.parametrize("name,args", [
    ("val_f32", dict(part="test")),
    ("val_f64", dict(part="calib", calib_fraction=0.57)),
    ("noreg", dict(part="test")),
    ("calibrated", dict(part="test")),
    ("sparse_classes", dict(part="all", thresholds="0.05:0.60:0.05,0.99")),
])
def test_same_document_as_the_cli(cli, golden, name, args):
    path = str(golden / f"{name}.h5")
    flags = ["--part", args["part"]]
    if "calib_fraction" in args:
        flags += ["--calib-fraction", args["calib_fraction"]]
    if name == "sparse_classes":
        # The CLI's GRID is one list; give Python the same list.
        grid = ",".join(repr(round(0.05 * k, 12)) for k in range(1, 13)) + ",0.99"
        flags += ["--thresholds", grid]
        args = dict(args, thresholds=grid)
    want = cli.json("evaluate", "--data", path, *flags, "--json", "-")
    got = calib.evaluate(calib.read_detections(path), **args)
    assert got == want
    # json.dumps of both: equal text means equal bits of every float (repr round-trips).
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)


def test_agrees_with_the_independent_reference(golden):
    expected = json.loads((golden / "val_f32.expected.json").read_text())
    got = calib.evaluate(golden / "val_f32.h5", part="test")
    for metric, value in expected["expected"]["metrics"].items():
        assert got["metrics"][metric] == pytest.approx(value, rel=1e-9, abs=1e-9), metric


def test_variant_no_curves_and_grid_forms(cli, golden):
    path = str(golden / "val_f64.h5")
    want = cli.json("evaluate", "--data", path, "--thresholds", "0.1,0.3", "--no-curves",
                    "--mca-variant", "uncertainty-toolbox", "--json", "-")
    det = calib.read_detections(path)
    import numpy as np
    for grid in ("0.1,0.3", [0.1, 0.3], np.array([0.1, 0.3])):
        got = calib.evaluate(det, thresholds=grid, curves=False, mca_variant="uncertainty-toolbox")
        assert got == want
    one = cli.json("evaluate", "--data", path, "--thresholds", "0.3", "--json", "-")
    assert calib.evaluate(det, thresholds=np.float64(0.3)) == one
    assert calib.evaluate(det, thresholds=0.3) == one


def test_with_artefacts_as_files_and_objects(cli, golden, tmp_path):
    path = str(golden / "val_f64.h5")
    a, b = str(tmp_path / "ts.json"), str(tmp_path / "dats.json")
    cli.run("fit", "--data", path, "--task", "cls", "--method", "TS", "--scope", "global",
            "--thresholds", "0.1,0.3", "--out", a, "--quiet")
    cli.run("fit", "--data", path, "--task", "reg", "--method", "DA-TS", "--scope", "global",
            "--thresholds", "0.1,0.3", "--out", b, "--quiet")
    want = cli.json("evaluate", "--data", path, "--part", "test", "--artefact", a,
                    "--artefact", b, "--json", "-")
    det = calib.read_detections(path)
    assert calib.evaluate(det, part="test", artefacts=[a, b]) == want
    assert calib.evaluate(det, part="test",
                          artefacts=[calib.Artefact.load(a), calib.Artefact.load(b)]) == want
    one = cli.json("evaluate", "--data", path, "--part", "test", "--artefact", a, "--json", "-")
    assert calib.evaluate(det, part="test", artefacts=[a]) == one


def test_errors_carry_the_cli_message(cli, golden):
    path = str(golden / "val_f64.h5")
    det = calib.read_detections(path)
    for py_args, flags in [(dict(part="middle"), ["--part", "middle"]),
                           (dict(thresholds="0.1:x:0.1"), ["--thresholds", "0.1:x:0.1"]),
                           (dict(mca_variant="other"), ["--mca-variant", "other"]),
                           (dict(thresholds="1.5"), ["--thresholds", "1.5"])]:
        with pytest.raises(ValueError) as e:
            calib.evaluate(det, **py_args)
        assert str(e.value) == as_keywords(cli.error("evaluate", "--data", path, *flags, expect=2))
