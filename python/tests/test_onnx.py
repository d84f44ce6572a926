"""Artefact.to_onnx writes what `calib export --format onnx` writes, byte for
byte (the models themselves run in onnxruntime in ctest onnx_export), and
onnx.checker accepts them; its errors are the command line's."""

import numpy as np
import pytest

import calib

onnx = pytest.importorskip("onnx", reason="Debian's python3-onnx (install-deps.sh --test) checks the models")
from onnx import TensorProto, helper  # noqa: E402


@pytest.fixture(scope="module")
def fitted(golden, tmp_path_factory):
    det = calib.read_detections(golden / "val_f64.h5")
    out = {}
    for task, method, scope in [("cls", "DA-TS", "classwise"), ("cls", "IR", "global"), ("reg", "Depth", "global")]:
        a = calib.fit(det, task=task, method=method, scope=scope, thresholds=[0.1, 0.3], seed=3,
                      fitter="de" if task == "reg" else None if method == "IR" else "ceres")
        path = tmp_path_factory.mktemp("onnx") / f"{task}-{method}-{scope}.json"
        a.save(path)
        out[(task, method, scope)] = calib.Artefact.load(path)
    return out


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("key", [("cls", "DA-TS", "classwise"), ("cls", "IR", "global"), ("reg", "Depth", "global")])
def test_to_onnx_is_calib_export(cli, fitted, tmp_path, key, precision):
    a = fitted[key]
    mine = tmp_path / "py.onnx"
    theirs = tmp_path / "cli.onnx"
    assert a.to_onnx(mine, threshold=0.3, precision=precision) == str(mine)
    cli.run("export", "--artefact", a.path, "--format", "onnx", "--threshold", 0.3, "--precision", precision,
            "--out", theirs)
    assert mine.read_bytes() == theirs.read_bytes()
    model = onnx.load(str(mine))
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["calib.method"] == key[1] and meta["calib.precision"] == precision
    names = [i.name for i in model.graph.input]
    assert names == {"DA-TS": ["logit", "label", "density"], "IR": ["logit"], "Depth": ["var", "ego_dist"]}[key[1]]


def test_a_model_of_an_in_memory_artefact_and_one_fit(golden, tmp_path):
    det = calib.read_detections(golden / "val_f64.h5")
    a = calib.fit(det, task="cls", method="PS", scope="global", thresholds=[0.2], fitter="ceres")
    a.to_onnx(tmp_path / "ps.onnx")  # the only fit: no threshold needed
    model = onnx.load(str(tmp_path / "ps.onnx"))
    onnx.checker.check_model(model)
    assert {p.key: p.value for p in model.metadata_props}["calib.threshold"] == "0.2"


def test_appended_to_a_detector(fitted, tmp_path):
    graph = helper.make_graph(
        [helper.make_node("Identity", ["x"], ["scores"]), helper.make_node("Cast", ["x"], ["cls"], to=TensorProto.INT64),
         helper.make_node("Sigmoid", ["x"], ["dens"])],
        "detector", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N"])],
        [helper.make_tensor_value_info("scores", TensorProto.FLOAT, ["N"]),
         helper.make_tensor_value_info("cls", TensorProto.INT64, ["N"]),
         helper.make_tensor_value_info("dens", TensorProto.FLOAT, ["N"])])
    detector = tmp_path / "detector.onnx"
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)]), str(detector))
    out = tmp_path / "calibrated.onnx"
    fitted[("cls", "DA-TS", "classwise")].to_onnx(out, threshold=0.3, append_to=detector,
                                                   connect={"logit": "scores", "label": "cls", "density": "dens"})
    model = onnx.load(str(out))
    onnx.checker.check_model(model, full_check=True)
    assert [o.name for o in model.graph.output] == ["scores", "cls", "dens", "score"]


def test_errors_are_the_command_lines(fitted, tmp_path):
    a = fitted[("cls", "DA-TS", "classwise")]
    with pytest.raises(ValueError, match="threshold: an ONNX model holds one fit"):
        a.to_onnx(tmp_path / "x.onnx")
    with pytest.raises(ValueError, match="threshold 0.2: .* has no fit at that threshold; its grid is 0.1,0.3"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.2)
    with pytest.raises(ValueError, match="precision 'half'"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.3, precision="half")
    with pytest.raises(ValueError, match="connect: feeds the calibrator"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.3, connect={"logit": "y"})
    with pytest.raises(FileNotFoundError, match="missing.onnx"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.3, append_to=tmp_path / "missing.onnx", connect={"logit": "y"})
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"\x0b junk")
    with pytest.raises(ValueError, match="junk.onnx: not a protocol-buffer message"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.3, append_to=junk, connect={"logit": "y"})
    with pytest.raises(ValueError, match="connect: expected a dict"):
        a.to_onnx(tmp_path / "x.onnx", threshold=0.3, append_to=junk, connect=["logit=y"])
    assert not (tmp_path / "x.onnx").exists()
    assert np.isfinite(a.thresholds).all()
