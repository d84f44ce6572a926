#!/usr/bin/env python3
"""The density histogram's golden fixture (calib report's query density by
corruption, apps/report/density_histogram.hpp), made once with numpy.

Writes dets.h5 (a calib.detections file: 400 detections whose densities
include 0, 1, every bin edge k/20 computed three ways, the doubles next to
them, and uniform draws) and expected.json: at thresholds 0 and 0.3 the
counts of numpy.histogram(density[sigmoid(logit) >= t], bins=20,
range=(0, 1)). No logit has a score within 1e-6 of 0.3, so the threshold
does not depend on the last bit of the sigmoid.

usage: /usr/bin/python3 make_density_histogram.py   (numpy 1.24, h5py)
"""
import json
import os

import h5py
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
rng = np.random.default_rng(28)
edges = np.linspace(0.0, 1.0, 21)
special = np.concatenate([
    [0.0, 1.0],
    edges,                                   # numpy's edges
    np.arange(21) / 20.0,                    # k / 20
    np.arange(21) * 0.05,                    # k * 0.05
    np.nextafter(edges, -1.0)[1:],           # just below each edge
    np.nextafter(edges, 2.0)[:-1],           # just above
])
density = np.concatenate([special, rng.uniform(0.0, 1.0, 400 - special.size)])
logit = rng.normal(-0.5, 1.5, density.size)
score = 1.0 / (1.0 + np.exp(-logit))
near = np.abs(score - 0.3) < 1e-6
logit[near] += 0.01
score = 1.0 / (1.0 + np.exp(-logit))
assert not np.any(np.abs(score - 0.3) < 1e-6)

with h5py.File(os.path.join(here, "dets.h5"), "w") as f:
    f.attrs["schema"] = "calib.detections"
    f.attrs.create("schema_version", 1, dtype=np.int64)
    f.attrs.create("class_names", ["car", "pedestrian"], dtype=h5py.string_dtype("utf-8"))
    f.attrs["split"] = "fog-3"
    g = f.create_group("detections")
    g.create_dataset("sample", data=(np.arange(density.size) // 4).astype(np.int64))
    g.create_dataset("label", data=(np.arange(density.size) % 2).astype(np.int32))
    g.create_dataset("matched", data=(np.arange(density.size) % 3 == 0).astype(np.uint8))
    g.create_dataset("logit", data=logit.astype(np.float64))
    g.create_dataset("center_dist", data=np.where(np.arange(density.size) % 3 == 0, 0.5, np.inf))
    g.create_dataset("density", data=density.astype(np.float64))

expected = {}
for t in (0.0, 0.3):
    counts, _ = np.histogram(density[score >= t], bins=20, range=(0.0, 1.0))
    expected[str(t)] = counts.tolist()
with open(os.path.join(here, "expected.json"), "w") as f:
    json.dump({"bins": 20, "counts": expected, "numpy": np.__version__}, f, indent=1)
    f.write("\n")
print(expected)
