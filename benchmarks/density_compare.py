#!/usr/bin/python3
"""calib's query density against its Python peers, side by side in one run
(benchmarks/density_peer.py: scikit-learn, numpy, PyTorch), whole processes,
run in turn (calib, peer, calib, peer, ...) so that the machine's drift
falls on both alike; medians of --runs, the ratio peer / calib, and each
process's peak RSS (GNU time):

- score: section 13's density of --score-rows queries x --dims x --classes
  classes under one gda model (calib density score against scikit-learn's
  GaussianMixture.score_samples with the same parameters), both reading the
  queries from HDF5 and writing a copy with the density; the two densities
  are compared.
- fit gda, fit gmm: the model on --train-rows training queries (calib density
  fit against per-class GaussianMixture fits and the quantiles).
- flow: seconds per epoch of the RealNVP (--flow-blocks blocks) on
  --flow-rows queries of one class, both at --threads threads: calib's from
  runs of 1 and 1 + --flow-epochs epochs (the difference, so that start-up,
  reading and the quantiles are not counted), PyTorch's timed inside its
  process (the median epoch of a run of 1 + --flow-epochs epochs).

Usage: benchmarks/density_compare.py CALIB_BINARY [--work DIR] [--runs R]
       [--score-rows N] [--dims D] [--classes C] [--train-rows N]
       [--gmm-components K] [--flow-rows N] [--flow-epochs E] [--flow-blocks B]
       [--threads T] [--only score,fit,flow]
The full figures of docs/density.md: --score-rows 1000000 --dims 256 --classes 10.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = [sys.executable, os.path.join(HERE, "density_peer.py")]


def timed(command, threads):
    """Wall seconds and peak RSS (MB) of one process."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    done = subprocess.run(["/usr/bin/time", "-f", "%e %M", *map(str, command)], capture_output=True,
                          text=True, env=env)
    if done.returncode != 0:
        sys.exit(f"{' '.join(map(str, command))} failed:\n{done.stderr}")
    wall, kb = done.stderr.strip().splitlines()[-1].split()
    return float(wall), int(kb) / 1024


def pair(name, calib_cmd, peer_cmd, runs, threads, rows):
    c, p = [], []
    for _ in range(runs):
        c.append(timed(calib_cmd, threads))
        p.append(timed(peer_cmd, threads))
    cm, pm = statistics.median(t for t, _ in c), statistics.median(t for t, _ in p)
    rows.append((name, cm, pm, pm / cm, max(m for _, m in c), max(m for _, m in p)))
    print(f"  {name}: calib {cm:.3f} s, peer {pm:.3f} s", flush=True)


def write_data(work, a):
    rng = np.random.default_rng(0)
    names = [f"class{c}" for c in range(a.classes)]
    centres = rng.normal(size=(a.classes, a.dims)) * 2
    mix = rng.normal(size=(a.dims, a.dims)) / np.sqrt(a.dims)
    label = (np.arange(a.train_rows) % a.classes).astype(np.int32)
    train = (centres[label] + rng.normal(size=(a.train_rows, a.dims)) @ mix).astype(np.float32)
    with h5py.File(os.path.join(work, "train.h5"), "w") as f:
        f.attrs["class_names"] = names
        f["features/query"] = train
        f["features/label"] = label
    with h5py.File(os.path.join(work, "flow.h5"), "w") as f:
        f.attrs["class_names"] = names[:1]
        x = rng.normal(size=(a.flow_rows, a.dims)) @ mix
        x[:, 1::2] += np.sin(x[:, 0::2])  # not Gaussian
        f["features/query"] = x.astype(np.float32)
        f["features/label"] = np.zeros(a.flow_rows, dtype=np.int32)
    n = a.score_rows
    with h5py.File(os.path.join(work, "dets.h5"), "w") as f:
        f.attrs["schema"] = "calib.detections"
        f.attrs["schema_version"] = 1
        f.attrs["class_names"] = names
        g = f.create_group("detections")
        lab = rng.integers(0, a.classes, size=n).astype(np.int32)
        g["sample"] = np.arange(n, dtype=np.int64) // 100
        g["label"] = lab
        g["logit"] = rng.normal(size=n).astype(np.float32)
        g["matched"] = np.zeros(n, dtype=np.uint8)
        g["center_dist"] = np.full(n, np.nan, dtype=np.float32)
        q = g.create_dataset("query", shape=(n, a.dims), dtype=np.float32)
        for b in range(0, n, 100000):
            m = min(100000, n - b)
            # Half as the training queries, half a little shifted (spread 1.03):
            # densities across [0, 1], as on a validation split.
            spread = np.where(rng.random(m) < 0.5, 1.0, 1.03)[:, None]
            q[b:b + m] = (centres[lab[b:b + m]] + spread * (rng.normal(size=(m, a.dims)) @ mix)).astype(np.float32)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("calib")
    p.add_argument("--work")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--score-rows", type=int, default=100000)
    p.add_argument("--dims", type=int, default=256)
    p.add_argument("--classes", type=int, default=10)
    p.add_argument("--train-rows", type=int, default=30000)
    p.add_argument("--gmm-components", type=int, default=3)
    p.add_argument("--flow-rows", type=int, default=2000)
    p.add_argument("--flow-epochs", type=int, default=2)
    p.add_argument("--flow-blocks", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--only", default="score,fit,flow")
    a = p.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="calib-density-")
    os.makedirs(work, exist_ok=True)
    only = set(a.only.split(","))
    print(f"data in {work}: {a.score_rows} queries to score, {a.train_rows} training queries, "
          f"D = {a.dims}, {a.classes} classes; {a.threads} threads; {a.runs} runs each", flush=True)
    write_data(work, a)
    w = lambda name: os.path.join(work, name)  # noqa: E731
    rows = []
    t = ["--threads", a.threads]
    subprocess.run([a.calib, "density", "fit", "--features", w("train.h5"), "--estimator", "gda",
                    "--out", w("gda.h5"), "--quiet"], check=True)
    if "score" in only:
        pair(f"score (gda, {a.score_rows} x {a.dims} x {a.classes})",
             [a.calib, "density", "score", "--model", w("gda.h5"), "--data", w("dets.h5"), "--out", w("c.h5"), "--quiet", *t],
             [*PEER, "score", w("gda.h5"), w("dets.h5"), w("p.h5")], a.runs, a.threads, rows)
        with h5py.File(w("c.h5"), "r") as c, h5py.File(w("p.h5"), "r") as q:
            diff = np.abs(c["detections/density"][:] - q["detections/density"][:]).max()
        print(f"  densities: largest difference {diff:.3g}")
    if "fit" in only:
        pair(f"fit gda ({a.train_rows} x {a.dims})",
             [a.calib, "density", "fit", "--features", w("train.h5"), "--estimator", "gda", "--out", w("g.h5"), "--quiet", *t],
             [*PEER, "fit", w("train.h5"), "gda"], a.runs, a.threads, rows)
        pair(f"fit gmm K={a.gmm_components} ({a.train_rows} x {a.dims})",
             [a.calib, "density", "fit", "--features", w("train.h5"), "--estimator", "gmm", "--n-components",
              a.gmm_components, "--out", w("m.h5"), "--quiet", *t],
             [*PEER, "fit", w("train.h5"), "gmm", a.gmm_components], a.runs, a.threads, rows)
    if "flow" in only:
        calib_runs, peer_epochs, peer_mb = [], [], []
        for _ in range(a.runs):
            for epochs in (1, 1 + a.flow_epochs):
                calib_runs.append((epochs, timed([a.calib, "density", "fit", "--features", w("flow.h5"),
                                                  "--estimator", "flow", "--epochs", epochs, "--blocks",
                                                  a.flow_blocks, "--min-class-samples", 2, "--out", w("f.h5"),
                                                  "--quiet", *t], a.threads)))
            env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
            done = subprocess.run(["/usr/bin/time", "-f", "%e %M", *PEER, "flow", w("flow.h5"),
                                   str(1 + a.flow_epochs), str(a.threads), "256", str(a.flow_blocks)],
                                  capture_output=True, text=True, env=env, check=True)
            peer_epochs.append(float(done.stdout.split()[-1]))
            peer_mb.append(int(done.stderr.strip().splitlines()[-1].split()[1]) / 1024)
        one = statistics.median(s for e, (s, _) in calib_runs if e == 1)
        more = statistics.median(s for e, (s, _) in calib_runs if e > 1)
        cs, ps = (more - one) / a.flow_epochs, statistics.median(peer_epochs)
        rows.append((f"flow epoch ({a.flow_rows} x {a.dims}, {a.flow_blocks} blocks)", cs, ps, ps / cs,
                     max(m for _, (_, m) in calib_runs), max(peer_mb)))
    print()
    print("| task | calib s | peer s | peer / calib | calib peak MB | peer peak MB |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, c, q, r, cm, pm in rows:
        print(f"| {name} | {c:.3f} | {q:.3f} | {r:.2f} | {cm:.0f} | {pm:.0f} |")


if __name__ == "__main__":
    main()
