#!/usr/bin/python3
"""Golden fixture of calib sweep --refit-bootstrap (tests/test_sweep_refit.cpp).

Refits are made the long way, independently of the sweep's own refits: for
each resample the sweep drew (read from its DIR/refit-draws.json: the draws
are this fixture's input, not what it checks), an explicit copy of the
drawn frames' rows is written with h5py (every row of a drawn frame, in file
order, frame after frame as listed, as often as drawn), `calib fit --part
all` fits it, and `calib evaluate` evaluates that artefact on each split.
numpy then gives each figure's mean, standard deviation (ddof=1) and
percentile interval (numpy.quantile's default "linear" method) over the
refits. The test holds the sweep's refit_spread to these.

Usage (from the repository root, Debian's interpreter: numpy 1.24, h5py):
  /usr/bin/python3 tests/golden/refit/make_refit_golden.py build/bin/calib
Writes tests/golden/refit/refit_golden.json (the same bytes on every run).
"""
import hashlib
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SYNTH = ["--samples", "200", "--shift-samples", "60", "--seed", "11"]
THRESHOLDS = "0.1,0.3"
REPLICATES, SEED, CONFIDENCE = 4, 3, 0.9
# (sweep job id, calib fit arguments)
JOBS = [
    ("cls-TS-global", ["--task", "cls", "--method", "TS", "--scope", "global"]),
    ("cls-DA-TS-global-g0.2", ["--task", "cls", "--method", "DA-TS", "--scope", "global", "--gamma", "0.2"]),
    ("reg-TS-classwise", ["--task", "reg", "--method", "TS", "--scope", "classwise"]),
]
CLS = ["dece", "laece", "laace", "nll", "brier"]
REG = ["mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"]


def run(calib, *args):
    return subprocess.run([calib, *args], check=True, capture_output=True, text=True).stdout


def sweep_args(data):
    return ["sweep", "--data", os.path.join(data, "val.h5"), "--shift", os.path.join(data, "shift", "snow-3.h5"),
            "--methods", "cls:TS,cls:DA-TS,reg:TS", "--scopes", "global,classwise", "--gamma", "0.2",
            "--thresholds", THRESHOLDS, "--refit-bootstrap", str(REPLICATES), "--refit-seed", str(SEED),
            "--refit-confidence", str(CONFIDENCE)]


def write_copy(source, samples, out):
    """The rows of every frame in `samples` (repeats included), in order."""
    with h5py.File(source, "r") as f:
        sample = f["detections/sample"][()]
        rows = np.concatenate([np.flatnonzero(sample == s) for s in samples])
        with h5py.File(out, "w") as g:
            for k, v in f.attrs.items():
                g.attrs[k] = v
            group = g.create_group("detections")
            for name, ds in f["detections"].items():
                group.create_dataset(name, data=ds[()][rows])
                for k, v in ds.attrs.items():
                    group[name].attrs[k] = v


def spread(values):
    values = np.asarray(values, dtype=np.float64)
    lo, hi = np.quantile(values, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2])
    return {"values": values.tolist(), "mean": float(values.mean()), "sd": float(values.std(ddof=1)),
            "interval": [float(lo), float(hi)]}


def main():
    calib = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "data")
        run(calib, "synth", "--out", data, *SYNTH)
        val = os.path.join(data, "val.h5")
        run(calib, *sweep_args(data), "--out", os.path.join(tmp, "sweep"))
        with open(os.path.join(tmp, "sweep", "refit-draws.json")) as f:
            draws = json.load(f)["draws"]
        splits = {"val-test": ["--data", val, "--part", "test"],
                  "snow-3": ["--data", os.path.join(data, "shift", "snow-3.h5")]}
        cases = {}
        for job, fit_args in JOBS:
            figures = {split: [] for split in splits}
            for r, samples in enumerate(draws):
                copy = os.path.join(tmp, f"copy-{r}.h5")
                write_copy(val, samples, copy)
                artefact = os.path.join(tmp, f"{job}-{r}.json")
                run(calib, "fit", "--data", copy, "--part", "all", "--thresholds", THRESHOLDS, *fit_args,
                    "--out", artefact, "--quiet")
                for split, args in splits.items():
                    e = json.loads(run(calib, "evaluate", *args, "--thresholds", THRESHOLDS, "--artefact",
                                       artefact, "--no-curves", "--json", "-"))
                    figures[split].append(e["metrics"])
            names = CLS if job.startswith("cls") else REG
            for split in splits:
                cases[f"{job}__{split}.json"] = {n: spread([m[n] for m in figures[split]]) for n in names}
        with open(val, "rb") as f:
            val_sha256 = hashlib.sha256(f.read()).hexdigest()
    golden = {"synth": SYNTH, "val_sha256": val_sha256, "thresholds": THRESHOLDS, "replicates": REPLICATES,
              "seed": SEED, "confidence": CONFIDENCE, "draws": draws, "cases": cases}
    with open(os.path.join(HERE, "refit_golden.json"), "w") as f:
        json.dump(golden, f, indent=1, sort_keys=True)
        f.write("\n")


if __name__ == "__main__":
    main()
