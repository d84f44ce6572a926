"""ONNX exports run in a real runtime (ctest onnx_export, tests/onnx/run_tests.sh).

Every method x scope of both tasks (the deployment fixtures of
tests/deploy/generate.cmake: 20 artefacts and two z_dens copies) is exported
with `calib export --format onnx` at both precisions, checked with
onnx.checker (full check, with shape inference), run in onnxruntime
(onnxruntime-node) on the golden vectors and on a whole detections file, and
compared with what `calib apply` writes for the same float32 inputs. A small
detector graph built here gets calibrators appended and must give the same.

Tolerances (docs/deployment.md, "ONNX: how close"):
- float64 models compute in double and round once to float32: the output
  must be calib's double rounded to float32, within one float32 ulp (onnxruntime's
  exp, log and tanh may differ from glibc's in the last bit of a double).
- float32 models: smooth maps within FLOAT32_SCORE_ATOL (confidences) and
  FLOAT32_VAR_RTOL (variances, relative), bounds derived from float32 rounding
  in the docs; isotonic and histogram maps must lie between calib's map at the
  feature u perturbed by +-FEATURE_RTOL relative (a float32 graph computes u
  to a few ulps, and a histogram edge or a steep isotonic segment turns that
  into a jump or a slope).
"""

import json
import os
import pathlib
import subprocess

import h5py
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

CALIB = os.environ["CALIB_BINARY"]
FIXTURES = pathlib.Path(os.environ["CALIB_DEPLOY_DIR"])
NODE_DIR = pathlib.Path(os.environ["CALIB_ONNX_NODE_DIR"])
TMP = pathlib.Path(os.environ["CALIB_TEST_TMP"]) / "onnx_export"
HERE = pathlib.Path(__file__).resolve().parent
THRESHOLD = "0.3"

FLOAT32_SCORE_ATOL = 1e-5
FLOAT32_VAR_RTOL = 1e-5
FEATURE_RTOL = 2.0**-18  # 64 float32 ulps


def fixture_ids():
    lines = (FIXTURES / "cases.inc").read_text().splitlines()
    return [line[line.index("(") + 1 : line.index(",")] for line in lines if line.startswith("CALIB_DEPLOY_CASE")]


IDS = fixture_ids()
PRECISIONS = ["float32", "float64"]


def calib(*args, expect=0):
    run = subprocess.run([CALIB, *map(str, args)], capture_output=True, text=True)
    assert run.returncode == expect, f"calib {' '.join(map(str, args))}: exit {run.returncode}\n{run.stdout}{run.stderr}"
    return run


def run_models(jobs, name):
    """Runs the jobs in one onnxruntime process; returns its per-job reports."""
    path = TMP / f"{name}.jobs.json"
    path.write_text(json.dumps(jobs))
    env = dict(os.environ, NODE_PATH=str(NODE_DIR / "node_modules"))
    run = subprocess.run(["node", str(HERE / "run_models.js"), str(path)], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    return [json.loads(line) for line in run.stdout.splitlines()]


def write_input(stem, name, array):
    path = TMP / f"{stem}.{name}.bin"
    array = np.ascontiguousarray(array)
    path.write_bytes(array.tobytes())
    return {"file": str(path), "dtype": str(array.dtype), "shape": list(array.shape)}


def artefact(fid):
    return json.loads((FIXTURES / f"{fid}.json").read_text())


def fit_at(doc, threshold=0.3):
    return next(f for f in doc["fits"] if f["threshold"] == threshold)


def write_detections(path, class_names, inputs):
    """A detections file holding ONNX inputs (float32 as the model takes them)."""
    n = len(inputs["label"])
    with h5py.File(path, "w") as h:
        h.attrs["schema"] = "calib.detections"
        h.attrs["schema_version"] = 1
        h.attrs["class_names"] = class_names
        d = h.create_group("detections")
        d["sample"] = np.arange(n, dtype=np.int64)
        d["label"] = inputs["label"].astype(np.int32)
        d["logit"] = inputs.get("logit", np.zeros(n, np.float32))
        d["matched"] = np.zeros(n, np.uint8)
        d["center_dist"] = np.full(n, np.nan, np.float32)
        d["ego_dist"] = inputs.get("ego_dist", np.ones(n, np.float32))
        d["density"] = inputs.get("density", np.full(n, 0.5, np.float32))
        if "z_dens" in inputs:
            d["z_dens"] = inputs["z_dens"]
        d["mean"] = np.zeros((n, 7), np.float32)
        d["var"] = inputs.get("var", np.ones((n, 7), np.float32))
        d["gt"] = np.full((n, 7), np.nan, np.float32)


def golden_inputs(fid):
    """The export's golden vectors as float32 ONNX inputs."""
    minimal = json.loads((FIXTURES / f"{fid}.min.json").read_text())
    golden = minimal["fits"][0]["golden"]
    g = golden["inputs"]
    out = {"label": np.asarray(g["label"], np.int64)}
    if "logit" in g:
        out["logit"] = np.asarray(g["logit"], np.float32)
    if "var" in g:
        out["var"] = np.asarray(g["var"], np.float32)
        out["ego_dist"] = np.asarray(g["ego_dist"], np.float32)
    density = np.asarray(g["density"], np.float32)
    if golden["density_input"] == "z_dens":
        out["z_dens"] = density
    elif golden["density_input"] == "raw":
        out["density"] = density
    return out


def file_inputs(zdens):
    """The fixtures' validation split as float32 ONNX inputs (z_dens added for the z_dens artefacts)."""
    with h5py.File(FIXTURES / "data" / "val.h5", "r") as h:
        d = h["detections"]
        out = {
            "label": d["label"][:].astype(np.int64),
            "logit": d["logit"][:].astype(np.float32),
            "density": d["density"][:].astype(np.float32),
            "var": d["var"][:].astype(np.float32),
            "ego_dist": d["ego_dist"][:].astype(np.float32),
        }
    if zdens:
        out["z_dens"] = ((out["density"] - 0.5) * 4.0).astype(np.float32)
        del out["density"]
    return out


def apply_expected(fid, stem, inputs, class_names):
    """calib apply's output on a detections file holding exactly these inputs."""
    data, out = TMP / f"{stem}.h5", TMP / f"{stem}.out.h5"
    write_detections(data, class_names, inputs)
    calib("apply", "--data", data, "--artefact", FIXTURES / f"{fid}.json", "--threshold", THRESHOLD, "--out", out)
    with h5py.File(out, "r") as h:
        name = "score_calibrated" if fid.startswith("cls") else "var_calibrated"
        return h["detections"][name][:]


def model_inputs(model_path):
    return [i.name for i in onnx.load(str(model_path)).graph.input]


@pytest.fixture(scope="session")
def runs():
    """Exports, calib apply and one onnxruntime process for every case."""
    TMP.mkdir(parents=True, exist_ok=True)
    results, jobs = {}, []
    for fid in IDS:
        doc = artefact(fid)
        cases = {"golden": golden_inputs(fid), "file": file_inputs(fid.endswith("_zdens"))}
        for data, inputs in cases.items():
            stem = f"{fid}.{data}"
            expected = apply_expected(fid, stem, inputs, doc["class_names"])
            for precision in PRECISIONS:
                model = TMP / f"{fid}.{precision}.onnx"
                if not model.exists():
                    calib("export", "--artefact", FIXTURES / f"{fid}.json", "--format", "onnx", "--threshold",
                          THRESHOLD, "--precision", precision, "--out", model)
                names = model_inputs(model)
                output = "score" if fid.startswith("cls") else "var_calibrated"
                out_file = TMP / f"{stem}.{precision}.out.bin"
                jobs.append({"model": str(model), "inputs": {n: write_input(stem, n, inputs[n]) for n in names},
                             "outputs": {output: str(out_file)}})
                results[(fid, precision, data)] = {"expected": expected, "out": out_file, "inputs": inputs,
                                                   "model": model, "doc": doc}
    for report, job in zip(run_models(jobs, "all"), jobs):
        key = next(k for k, v in results.items() if str(v["out"]) == list(job["outputs"].values())[0])
        results[key]["report"] = report
    return results


def onnx_output(run):
    values = np.fromfile(run["out"], dtype=np.float32)
    return values.reshape(run["expected"].shape)


def feature_envelope(run, expected_shape):
    """calib's isotonic or histogram map at u(1 -+ FEATURE_RTOL): the range a float32 feature may land in."""
    doc, inputs = run["doc"], run["inputs"]
    fit = fit_at(doc)
    method = doc["method"]
    label = inputs["label"]
    p = 1.0 / (1.0 + np.exp(-inputs["logit"].astype(np.float64)))
    lo = np.empty(expected_shape)
    hi = np.empty(expected_shape)
    classes = doc["class_names"]
    for c, name in enumerate(classes):
        rows = label == c
        if not rows.any():
            continue
        entry = fit["classes"][name] if doc["scope"] == "classwise" else fit["global"]
        params = entry["params"]
        if method == "DA-IR":
            stats = fit["density"][name]
            if stats.get("pooled"):
                stats = fit["density_pooled"]
            z = (inputs["density"][rows].astype(np.float64) - stats["mu"]) / stats["sigma"]
            terms = [params["w_s"] * p[rows], params["w_d"] * z, np.full(rows.sum(), params["b"])]
            u = terms[0] + terms[1] + terms[2]
            du = FEATURE_RTOL * (np.abs(terms[0]) + np.abs(terms[1]) + np.abs(terms[2])) + 1e-12
        else:
            u = p[rows]
            du = FEATURE_RTOL * np.abs(u) + 1e-12
        if method == "HB":
            edges, values = np.asarray(entry["histogram"]["edges"]), np.asarray(entry["histogram"]["values"])
            first = np.searchsorted(edges, u - du, side="right")
            last = np.searchsorted(edges, u + du, side="right")
            lo[rows] = [values[a : b + 1].min() for a, b in zip(first, last)]
            hi[rows] = [values[a : b + 1].max() for a, b in zip(first, last)]
        else:
            x, y = np.asarray(entry["isotonic"]["x"]), np.asarray(entry["isotonic"]["y"])
            lo[rows] = np.interp(u - du, x, y)
            hi[rows] = np.interp(u + du, x, y)
    return lo, hi


def depth_scale(run, magnitude):
    """Depth's a d + b can cancel: its error is relative to |a| d + |b|, not to the output."""
    doc = run["doc"]
    if doc["method"] != "Depth":
        return magnitude
    fit, inputs = fit_at(doc), run["inputs"]
    scale = magnitude.copy()
    for c, name in enumerate(doc["class_names"]):
        rows = inputs["label"] == c
        entry = fit["classes"][name] if doc["scope"] == "classwise" else fit["global"]
        for k, output in enumerate(["x", "y", "z", "l", "w", "h", "yaw"]):
            a, b = entry["params"][output]["a"], entry["params"][output]["b"]
            terms = np.abs(a) * inputs["ego_dist"][rows].astype(np.float64) + abs(b)
            scale[rows, k] = np.maximum(scale[rows, k], terms)
    return scale


def assert_matches(fid, precision, run):
    got = onnx_output(run).astype(np.float64)
    expected = run["expected"]
    expected32 = expected.astype(np.float32).astype(np.float64)
    assert np.array_equal(np.isnan(got), np.isnan(expected)), f"{fid} {precision}: NaN where calib has none"
    finite = ~np.isnan(expected)
    if precision == "float64":
        err = np.abs(got - expected32)
        allowed = np.spacing(np.abs(expected32).astype(np.float32)).astype(np.float64)
        worst = np.argmax(np.where(finite, err - allowed, -np.inf))
        assert (err[finite] <= allowed[finite]).all(), (
            f"{fid} float64: {got.flat[worst]!r} against calib's {expected.flat[worst]!r} at row {worst}")
        return
    method = run["doc"]["method"]
    if fid.startswith("reg"):
        err = np.abs(got - expected) / depth_scale(run, np.abs(expected))
        assert (err[finite] <= FLOAT32_VAR_RTOL).all(), f"{fid} float32: relative error {err[finite].max():.3g}"
    elif method in ("IR", "HB", "DA-IR"):
        lo, hi = feature_envelope(run, expected.shape)
        slack = np.spacing(np.float32(1.0)).astype(np.float64)
        inside = (got >= np.minimum(lo, expected) - slack) & (got <= np.maximum(hi, expected) + slack)
        bad = np.flatnonzero(~inside & finite)
        assert bad.size == 0, (f"{fid} float32: row {bad[0]} gives {got[bad[0]]!r}, calib {expected[bad[0]]!r}, "
                               f"envelope [{lo[bad[0]]!r}, {hi[bad[0]]!r}]")
    else:
        err = np.abs(got - expected)
        assert (err[finite] <= FLOAT32_SCORE_ATOL).all(), f"{fid} float32: error {err[finite].max():.3g}"


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("fid", IDS)
def test_the_checker_accepts_the_model(fid, precision, runs):
    model = onnx.load(str(runs[(fid, precision, "golden")]["model"]))
    onnx.checker.check_model(model, full_check=True)
    assert model.opset_import[0].version == 13 and model.opset_import[0].domain == ""
    ops = {n.op_type for n in model.graph.node}
    # Standard operators of the default domain only.
    assert all(n.domain == "" for n in model.graph.node)
    assert ops <= {"Add", "Sub", "Mul", "Div", "Neg", "Abs", "Exp", "Log", "Tanh", "Less", "Greater", "Equal",
                   "Or", "And", "Not", "Where", "Gather", "Cast", "Reshape", "Identity"}, ops
    meta = {p.key: p.value for p in model.metadata_props}
    doc = runs[(fid, precision, "golden")]["doc"]
    assert meta["calib.method"] == doc["method"] and meta["calib.scope"] == doc["scope"]
    assert meta["calib.threshold"] == THRESHOLD and meta["calib.precision"] == precision


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("fid", IDS)
def test_onnxruntime_gives_calib_apply_on_the_golden_vectors(fid, precision, runs):
    assert_matches(fid, precision, runs[(fid, precision, "golden")])


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("fid", IDS)
def test_onnxruntime_gives_calib_apply_on_a_whole_detections_file(fid, precision, runs):
    run = runs[(fid, precision, "file")]
    assert len(run["inputs"]["label"]) > 1000
    assert_matches(fid, precision, run)


def test_inputs_are_the_contract(runs):
    """Inputs by name, type and shape: DESIGN section 15."""
    for fid in IDS:
        model = onnx.load(str(runs[(fid, "float32", "golden")]["model"]))
        doc = runs[(fid, "float32", "golden")]["doc"]
        fit = fit_at(doc)
        types = {}
        for v in list(model.graph.input) + list(model.graph.output):
            t = v.type.tensor_type
            types[v.name] = (t.elem_type, [d.dim_value or d.dim_param for d in t.shape.dim])
        f32, i64 = TensorProto.FLOAT, TensorProto.INT64
        want = {}
        aware = doc["method"] in ("DA-TS", "DA-PS", "DA-IR")
        zdens = fit.get("density_source") == "z_dens"
        if fid.startswith("cls"):
            want["logit"] = (f32, ["N"])
            want["score"] = (f32, ["N"])
        else:
            want["var"] = (f32, ["N", 7])
            want["var_calibrated"] = (f32, ["N", 7])
            if doc["method"] == "Depth":
                want["ego_dist"] = (f32, ["N"])
        if doc["scope"] == "classwise" or (aware and not zdens):
            want["label"] = (i64, ["N"])
        if aware:
            want["z_dens" if zdens else "density"] = (f32, ["N"])
        assert types == want, fid


def test_a_label_outside_the_classes_gives_nan(runs):
    jobs, stems = [], []
    for fid in ["cls_ts_classwise", "cls_ir_classwise", "cls_hb_global", "reg_da_ts_classwise"]:
        run = runs[(fid, "float32", "golden")]
        inputs = {k: v[:4].copy() for k, v in run["inputs"].items()}
        inputs["label"] = np.array([-1, 10, 0, 1 << 40], np.int64)
        names = model_inputs(run["model"])
        output = "score" if fid.startswith("cls") else "var_calibrated"
        stem = f"{fid}.badlabel"
        out = TMP / f"{stem}.bin"
        jobs.append({"model": str(run["model"]), "inputs": {n: write_input(stem, n, inputs[n]) for n in names},
                     "outputs": {output: str(out)}})
        stems.append((fid, out))
    run_models(jobs, "badlabel")
    for fid, out in stems:
        values = np.fromfile(out, dtype=np.float32).reshape(4, -1)
        if "label" in model_inputs(runs[(fid, "float32", "golden")]["model"]):
            assert np.isnan(values[[0, 1, 3]]).all() and not np.isnan(values[2]).any(), fid
        else:
            assert not np.isnan(values).any(), fid


# ---- a detector with calibrators appended


def detector(path, opset, extra_output=None):
    """A small 'detector': features x [N,4] -> a logit, a label, a density, variances and an ego distance."""
    rng = np.random.default_rng(5)
    w_logit = helper.make_tensor("w_logit", TensorProto.FLOAT, [4, 1], rng.normal(0, 2, 4).astype(np.float32))
    w_var = helper.make_tensor("w_var", TensorProto.FLOAT, [4, 7], rng.normal(0, 0.5, 28).astype(np.float32))
    flat = helper.make_tensor("flat", TensorProto.INT64, [1], [-1])
    nodes = [
        helper.make_node("MatMul", ["x", "w_logit"], ["logit_col"]),
        helper.make_node("Reshape", ["logit_col", "flat"], ["det_logit"]),
        helper.make_node("ArgMax", ["x"], ["det_label"], axis=1, keepdims=0),
        helper.make_node("Sigmoid", ["det_logit"], ["det_density"]),
        helper.make_node("MatMul", ["x", "w_var"], ["var_log"]),
        helper.make_node("Exp", ["var_log"], ["det_var"]),
        helper.make_node("Abs", ["det_logit"], ["abs_logit"]),
        helper.make_node("Mul", ["abs_logit", "ten"], ["det_ego"]),
    ]
    ten = helper.make_tensor("ten", TensorProto.FLOAT, [], [10.0])
    outputs = [
        helper.make_tensor_value_info("det_logit", TensorProto.FLOAT, ["N"]),
        helper.make_tensor_value_info("det_label", TensorProto.INT64, ["N"]),
        helper.make_tensor_value_info("det_density", TensorProto.FLOAT, ["N"]),
        helper.make_tensor_value_info("det_var", TensorProto.FLOAT, ["N", 7]),
        helper.make_tensor_value_info("det_ego", TensorProto.FLOAT, ["N"]),
    ]
    if extra_output:
        nodes.append(helper.make_node("Identity", ["det_logit"], [extra_output]))
        outputs.append(helper.make_tensor_value_info(extra_output, TensorProto.FLOAT, ["N"]))
    graph = helper.make_graph(nodes, "detector", [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N", 4])],
                              outputs, initializer=[w_logit, w_var, flat, ten])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", opset)], producer_name="test")
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return [o.name for o in outputs]


CONNECT = {"logit": "det_logit", "label": "det_label", "density": "det_density", "var": "det_var",
           "ego_dist": "det_ego"}


def append(base, fid, out, connect=None, expect=0):
    wanted = connect if connect is not None else [f"{k}={v}" for k, v in CONNECT.items()
                                                   if k in fit_inputs(fid)]
    args = ["export", "--artefact", FIXTURES / f"{fid}.json", "--format", "onnx", "--threshold", THRESHOLD,
            "--append-to", base, "--out", out]
    for c in wanted:
        args += ["--connect", c]
    return calib(*args, expect=expect)


def fit_inputs(fid):
    model = TMP / f"{fid}.float32.onnx"
    return model_inputs(model)


@pytest.mark.parametrize("opset", [11, 13, 17])
def test_a_detector_with_both_calibrators_appended_gives_calib_apply(opset, runs):
    base = TMP / f"detector{opset}.onnx"
    outputs = detector(base, opset)
    cls_id, reg_id = "cls_da_ir_classwise", "reg_depth_classwise"
    once, twice = TMP / f"detector{opset}.cls.onnx", TMP / f"detector{opset}.calibrated.onnx"
    append(base, cls_id, once)
    append(once, reg_id, twice)
    model = onnx.load(str(twice))
    onnx.checker.check_model(model, full_check=True)
    assert [o.name for o in model.graph.output] == outputs + ["score", "var_calibrated"]
    assert model.opset_import[0].version == opset
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["calib.score.method"] == "DA-IR" and meta["calib.var_calibrated.method"] == "Depth"

    rng = np.random.default_rng(opset)
    x = rng.normal(0, 1, (3000, 4)).astype(np.float32)
    stem = f"detector{opset}"
    files = {name: TMP / f"{stem}.{name}.bin" for name in outputs + ["score", "var_calibrated"]}
    plain = {name: TMP / f"{stem}.plain.{name}.bin" for name in outputs}
    run_models([{"model": str(twice), "inputs": {"x": write_input(stem, "x", x)},
                 "outputs": {k: str(v) for k, v in files.items()}},
                {"model": str(base), "inputs": {"x": write_input(stem, "x", x)},
                 "outputs": {k: str(v) for k, v in plain.items()}}], stem)
    det = {name: np.fromfile(files[name], dtype=np.int64 if name == "det_label" else np.float32)
           for name in outputs}
    for name in outputs:  # the detector's own outputs are kept, unchanged
        assert files[name].read_bytes() == plain[name].read_bytes(), name
    det["det_var"] = det["det_var"].reshape(-1, 7)
    inputs = {"label": det["det_label"], "logit": det["det_logit"], "density": det["det_density"],
              "var": det["det_var"], "ego_dist": det["det_ego"]}
    names = runs[(cls_id, "float32", "golden")]["doc"]["class_names"]
    for fid, output in [(cls_id, "score"), (reg_id, "var_calibrated")]:
        expected = apply_expected(fid, f"{stem}.{fid}", inputs, names)
        run = {"out": files[output], "expected": expected, "inputs": inputs, "doc": artefact(fid)}
        assert_matches(fid, "float32", run)


@pytest.fixture(scope="session")
def base_model(runs):
    base = TMP / "detector_errors.onnx"
    detector(base, 13)
    return base


@pytest.mark.parametrize("connect,status,message", [
    (["logit=det_logit", "labels=det_label"], 2, "--connect labels=det_label: 'labels' is not a calibrator input"),
    (["logit=det_logit", "label=no_such_tensor"], 2, "--connect label=no_such_tensor: "),
    (["logit=det_logit"], 2, "fit reads logit, label; give label=TENSOR too"),
    (["logit=det_logit", "label=det_label", "label=det_label"], 2, "label is connected twice"),
    (["logit=det_logit", "label=det_label", "density=det_density"], 2,
     "--connect density=det_density: this TS classwise fit does not read density"),
    (["logit=det_logit", "label=det_logit"], 3,
     "--connect label=det_logit: *declares 'det_logit' as [N] float32; the calibrator's label is [N] int64"),
    (["logit=det_var", "label=det_label"], 3,
     "--connect logit=det_var: *declares 'det_var' as [N,7] float32; the calibrator's logit is [N] float32"),
    (["logit", "label=det_label"], 2, "--connect 'logit': expected INPUT=TENSOR"),
])
def test_bad_connections_are_refused_naming_them(base_model, connect, status, message):
    run = append(base_model, "cls_ts_classwise", TMP / "refused.onnx", connect=connect, expect=status)
    assert all(part in run.stderr for part in message.split("*")), run.stderr
    assert not (TMP / "refused.onnx").exists()


def test_a_var_without_seven_columns_is_refused(runs):
    base = TMP / "detector_var.onnx"
    detector(base, 13)
    model = onnx.load(str(base))
    model.graph.output[3].type.tensor_type.shape.dim[1].dim_value = 6
    onnx.save(model, str(base))
    run = append(base, "reg_ts_global", TMP / "refused.onnx", connect=["var=det_var"], expect=3)
    assert "var needs 7 columns" in run.stderr and "[N,6] float32" in run.stderr


def test_models_that_cannot_take_a_calibrator_are_refused(runs):
    clash = TMP / "detector_clash.onnx"
    detector(clash, 13, extra_output="score")
    run = append(clash, "cls_ts_global", TMP / "refused.onnx", connect=["logit=det_logit"], expect=3)
    assert "already has a tensor named 'score'" in run.stderr
    old = TMP / "detector_opset9.onnx"
    model = helper.make_model(helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                                                [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["N"])],
                                                [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["N"])]),
                              opset_imports=[helper.make_opsetid("", 9)])
    onnx.save(model, str(old))
    run = append(old, "cls_ts_global", TMP / "refused.onnx", connect=["logit=y"], expect=3)
    assert "opset 9" in run.stderr and "opset 11 or later" in run.stderr
    junk = TMP / "not_a_model.onnx"
    junk.write_bytes(b"\xff\xff\xff\xff not protobuf")
    run = append(junk, "cls_ts_global", TMP / "refused.onnx", connect=["logit=y"], expect=3)
    assert "not_a_model.onnx" in run.stderr
    run = append(TMP / "missing.onnx", "cls_ts_global", TMP / "refused.onnx", connect=["logit=y"], expect=3)
    assert "missing.onnx: not a regular file" in run.stderr
