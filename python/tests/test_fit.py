"""calib.fit and Artefact against `calib fit` + `calib apply` on the same
file and settings: the same artefact (but wall times) and the same bits."""

import json

import numpy as np
import pytest

import calib

from conftest import as_keywords, without_seconds

CASES = [
    dict(task="cls", method="TS", scope="global"),
    dict(task="cls", method="DA-PS", scope="classwise"),
    dict(task="cls", method="IR", scope="classwise"),
    dict(task="cls", method="HB", scope="global"),
    dict(task="cls", method="DA-TS", scope="global", fitter="nlopt", gamma=0.35),
    dict(task="cls", method="PS", scope="global", fitter="ceres", objective="brier"),
    dict(task="reg", method="DA-TS", scope="global"),
    dict(task="reg", method="Depth", scope="classwise"),
    dict(task="reg", method="TS", scope="global", objective="gaussian-nll", fitter="ceres"),
    # The search settings: the flags of the same names.
    dict(task="cls", method="PS", scope="classwise", fitter="de", de_strategy="rand1bin", de_mutation="0.6",
         de_recombination=0.9, de_polish="none", bounds="a=0.1:5,b=-3:3"),
    dict(task="cls", method="DA-IR", scope="global", fitter="de", da_ir_search="full", de_popsize=6,
         de_tol=0.05),
    dict(task="cls", method="TS", scope="global", fitter="nlopt", nlopt_algorithm="GN_DIRECT_L",
         nlopt_maxeval=300),
    dict(task="reg", method="TS", scope="global", fitter="de", de_init="sobol", de_updating="deferred",
         de_maxiter=40, de_atol=1e-6),
]


def cli_flags(case):
    flags = []
    for key, value in case.items():
        flags += [f"--{key.replace('_', '-')}", value]
    return flags


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(map(str, c.values())))
def test_same_artefact_and_outputs_as_the_cli(cli, golden, tmp_path, case):
    path = str(golden / "val_f64.h5")
    out = tmp_path / "a.json"
    cli.run("fit", "--data", path, *cli_flags(case), "--thresholds", "0.1,0.3", "--seed", 7,
            "--out", out, "--quiet")
    artefact = calib.fit(calib.read_detections(path), thresholds="0.1,0.3", seed=7, **case)
    assert without_seconds(artefact.to_dict()) == without_seconds(json.loads(out.read_text()))

    applied = tmp_path / "applied.h5"
    cli.run("apply", "--data", path, "--artefact", out, "--threshold", 0.3, "--out", applied)
    back = calib.read_detections(applied)
    got = artefact.apply(calib.read_detections(path), 0.3)
    if case["task"] == "cls":
        assert got.shape == (len(back),)
        np.testing.assert_array_equal(got, back.score_calibrated)
    else:
        assert got.shape == (len(back), 7)
        np.testing.assert_array_equal(got, back.var_calibrated)


def test_save_load_and_document(golden, tmp_path, cli):
    det = calib.read_detections(golden / "val_f64.h5")
    a = calib.fit(det, task="cls", method="PS", scope="classwise", thresholds=[0.2])
    assert a.task == "classification" and a.method == "PS" and a.thresholds == [0.2]
    a.save(tmp_path / "ps.json")
    assert a.path == str(tmp_path / "ps.json")
    b = calib.Artefact.load(tmp_path / "ps.json")
    assert b.to_dict() == a.to_dict()
    c = calib.Artefact(json.loads((tmp_path / "ps.json").read_text()))
    np.testing.assert_array_equal(c.apply(det, 0.2), a.apply(det, 0.2))
    # to_dict is a copy: editing it leaves the artefact alone.
    doc = a.to_dict()
    doc["fits"] = []
    assert len(a.to_dict()["fits"]) == 1
    # The CLI applies the saved file as it applies its own.
    cli.run("apply", "--data", golden / "val_f64.h5", "--artefact", tmp_path / "ps.json",
            "--threshold", 0.2, "--out", tmp_path / "o.h5")
    np.testing.assert_array_equal(calib.read_detections(tmp_path / "o.h5").score_calibrated,
                                  a.apply(det, 0.2))


def test_errors(golden, tmp_path, cli):
    path = str(golden / "val_f64.h5")
    det = calib.read_detections(path)
    a = calib.fit(det, task="cls", method="TS", scope="global", thresholds=[0.2])
    with pytest.raises(ValueError, match=r"threshold 0.3: artefact has no fit at that threshold; its grid is 0.2"):
        a.apply(det, 0.3)
    with pytest.raises(ValueError, match=r"^method \(task cls\): 'XX' is not a classification method; use TS, PS"):
        calib.fit(det, task="cls", method="XX")
    with pytest.raises(ValueError, match=r"^scope: 'both' is not one of global, classwise"):
        calib.fit(det, task="cls", method="TS", scope="both")
    # Nothing has sigmoid(logit) >= 0.9999: the fit fails (the CLI exits 4).
    message = cli.error("fit", "--data", path, "--task", "cls", "--method", "TS", "--scope",
                        "global", "--thresholds", "0.9999", "--out", tmp_path / "x.json", expect=4)
    with pytest.raises(calib.FitError) as e:
        calib.fit(det, task="cls", method="TS", thresholds="0.9999")
    assert str(e.value) == message and isinstance(e.value, ValueError)
    with pytest.raises(FileNotFoundError, match="cannot open the artefact"):
        calib.Artefact.load(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text('{"schema": "calib.artefact", "schema_version": 99}')
    with pytest.raises(ValueError, match="bad.json"):
        calib.Artefact.load(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="mine"):
        calib.Artefact({"schema": "something else"}, source="mine")
    # A regression artefact needs var; a detections without it is refused with the CLI's words.
    noreg = calib.read_detections(golden / "noreg.h5")
    r = calib.fit(det, task="reg", method="TS", thresholds=[0.2])
    with pytest.raises(ValueError, match="needs /detections/var"):
        r.apply(noreg, 0.2)


def test_search_settings_as_python_values_and_their_errors(golden, tmp_path, cli):
    path = str(golden / "val_f64.h5")
    det = calib.read_detections(path)
    # A dict of bounds and a pair of mutation factors are the flags' text.
    as_values = calib.fit(det, task="cls", method="PS", thresholds=[0.2], seed=3, fitter="de",
                          bounds={"a": (0.1, 5), "b": (-3, 3)}, de_mutation=(0.5, 0.9))
    as_text = calib.fit(det, task="cls", method="PS", thresholds=[0.2], seed=3, fitter="de",
                        bounds="a=0.1:5,b=-3:3", de_mutation="0.5,0.9")
    assert without_seconds(as_values.to_dict()) == without_seconds(as_text.to_dict())
    # numpy's scalars as Python's numbers.
    as_numpy = calib.fit(det, task="cls", method="PS", thresholds=[0.2], seed=3, fitter="de",
                         bounds={"a": (np.float64(0.1), np.int64(5)), "b": (-3, 3)},
                         de_mutation=(np.float32(0.5), 0.9), de_popsize=np.int64(15))
    assert without_seconds(as_numpy.to_dict()) == without_seconds(as_text.to_dict())
    settings = as_values.to_dict()["fits"][0]["fit"]["settings"]
    assert settings["bounds"] == "a=0.1:5,b=-3:3"
    assert (settings["mutation_lo"], settings["mutation_hi"]) == (0.5, 0.9)
    # Out of range: the command line's message, word for word.
    message = cli.error("fit", "--data", path, "--task", "cls", "--method", "TS", "--scope",
                        "global", "--fitter", "de", "--de-popsize", 0, "--out", tmp_path / "x.json",
                        expect=2)
    assert message.splitlines()[0] == "--de-popsize: '0' must be an integer in [1, 10000]"
    with pytest.raises(ValueError) as e:
        calib.fit(det, task="cls", method="TS", fitter="de", de_popsize=0)
    assert str(e.value) == as_keywords(message.splitlines()[0])
    # A setting the method does not use is refused, as the command line refuses it.
    message = cli.error("fit", "--data", path, "--task", "cls", "--method", "TS", "--scope",
                        "global", "--da-ir-search", "full", "--out", tmp_path / "x.json",
                        expect=2)
    with pytest.raises(ValueError) as e:
        calib.fit(det, task="cls", method="TS", da_ir_search="full")
    assert str(e.value) == as_keywords(message)
    with pytest.raises(ValueError, match=r"^nlopt_maxeval does not apply here: it sets NLopt \(fitter nlopt\)"):
        calib.fit(det, task="reg", method="TS", nlopt_maxeval=100)


def test_pickle_keeps_the_artefact(golden):
    import pickle
    det = calib.read_detections(golden / "val_f64.h5")
    est = calib.ConfidenceCalibrator(method="IR", scope="classwise")
    est.fit(det.logit, det.matched, label=det.label)
    back = pickle.loads(pickle.dumps(est))
    assert back.get_params() == est.get_params()
    assert back.artefact_.to_dict() == est.artefact_.to_dict()
    np.testing.assert_array_equal(back.predict_proba(det.logit, label=det.label),
                                  est.predict_proba(det.logit, label=det.label))
