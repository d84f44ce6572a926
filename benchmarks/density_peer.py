#!/usr/bin/python3
"""The Python peers of benchmarks/density_compare.py, one process each, doing
what the calib command beside them does with scikit-learn, numpy and PyTorch:

  density_peer.py score MODEL.h5 DETS.h5 OUT.h5
      section 13's density of DETS.h5's /detections/query under a calib gda
      model (its means and covariances, read with h5py, in scikit-learn
      GaussianMixture objects; score_samples per class, the marginal with
      scipy's logsumexp, the predicted class's quantiles), written into a
      copy of DETS.h5 as calib density score writes it.
  density_peer.py fit TRAIN.h5 gda|gmm [K]
      per class GaussianMixture(n_components = 1 (gda) or K, reg_covar 0 for
      gda, random_state 0), then the training log-densities' quantiles, as
      calib density fit does.
  density_peer.py flow TRAIN.h5 EPOCHS THREADS BATCH BLOCKS
      the same RealNVP (tests/golden/density/make_density_golden.py's, in
      float32, PyTorch's usual precision) trained per class by Adam with the
      linear learning-rate decay, torch.set_num_threads(THREADS); prints
      the median seconds of an epoch ("epoch_seconds S").
"""
import os
import shutil
import statistics
import sys
import time

import h5py
import numpy as np
import scipy.special
from sklearn.mixture import GaussianMixture
from sklearn.mixture._gaussian_mixture import _compute_precision_cholesky

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "golden", "density"))


def read_train(path):
    with h5py.File(path, "r") as f:
        return f["features/query"][:], f["features/label"][:]


def score(model_path, dets_path, out_path):
    with h5py.File(model_path, "r") as m:
        classes = len(m.attrs["class_names"])
        mixtures, log_prior, quantiles = [], [], []
        for c in range(classes):
            g = m[f"classes/{c}"]
            p = m[f"classes/{c}/parameters"] if g.attrs["fallback"] == "" else m["pooled/parameters"]
            gm = GaussianMixture(n_components=1)
            gm.weights_ = p["weights"][:]
            gm.means_ = p["means"][:]
            gm.covariances_ = p["covariances"][:]
            gm.precisions_cholesky_ = _compute_precision_cholesky(gm.covariances_, "full")
            mixtures.append(gm)
            log_prior.append(g.attrs["log_prior"])
            quantiles.append(g.attrs["quantiles"])
    with h5py.File(dets_path, "r") as f:
        query = f["detections/query"][:]
        label = f["detections/label"][:]
    log_q = np.stack([gm.score_samples(query) for gm in mixtures], axis=1)
    marginal = scipy.special.logsumexp(log_q + np.array(log_prior), axis=1)
    q = np.array(quantiles)[label]
    density = np.clip((marginal - q[:, 0]) / (q[:, 1] - q[:, 0]), 0, 1)
    shutil.copyfile(dets_path, out_path)
    with h5py.File(out_path, "a") as f:
        if "density" in f["detections"]:
            del f["detections/density"]
        f["detections/density"] = density


def fit(train_path, estimator, k):
    x, y = read_train(train_path)
    x = x.astype(np.float64)
    fits = []
    for c in range(int(y.max()) + 1):
        gm = GaussianMixture(n_components=1 if estimator == "gda" else k,
                             reg_covar=0.0 if estimator == "gda" else 1e-6, random_state=0)
        fits.append(gm.fit(x[y == c]))
    log_q = np.stack([gm.score_samples(x) for gm in fits], axis=1)
    prior = np.bincount(y) / len(y)
    marginal = scipy.special.logsumexp(log_q + np.log(prior), axis=1)
    return [np.quantile(marginal[y == c], [0.001, 0.999]) for c in range(len(fits))]


def flow(train_path, epochs, threads, batch, blocks):
    import torch
    from make_density_golden import RealNVP
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    x, y = read_train(train_path)
    seconds = []
    for c in range(int(y.max()) + 1):
        xc = x[y == c]
        model = RealNVP(x.shape[1], blocks, 32, xc.mean(axis=0), xc.std(axis=0), dtype=torch.float32)
        with torch.no_grad():
            for b in model.blocks:
                b.outer.weight.zero_()
                b.outer.bias.zero_()
        optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
        schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, lambda e: 1 - e / epochs)
        data = torch.tensor(xc)
        for _ in range(epochs):
            start = time.perf_counter()
            order = torch.randperm(len(data))
            for b in range(0, len(data), batch):
                optimiser.zero_grad()
                (-model.log_prob(data[order[b:b + batch]]).mean()).backward()
                optimiser.step()
            schedule.step()
            seconds.append(time.perf_counter() - start)
    print(f"epoch_seconds {statistics.median(seconds)}")


if __name__ == "__main__":
    command = sys.argv[1]
    if command == "score":
        score(*sys.argv[2:5])
    elif command == "fit":
        fit(sys.argv[2], sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 1)
    elif command == "flow":
        flow(sys.argv[2], *map(int, sys.argv[3:7]))
    else:
        sys.exit(f"density_peer.py: unknown command {command!r}")
