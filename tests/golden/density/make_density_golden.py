#!/usr/bin/python3
"""Golden fixtures for calib's query-density estimators (DESIGN section 13).

Written from DESIGN section 13, docs/density.md and the libraries' own
documentation, not from calib's C++:

- gaussian.json: per-class training queries (one class with fewer queries
  than features, so that its covariance needs DDU's jitter), held-out
  queries; the maximum-likelihood mean and covariance (divisor N) and the
  jitter of DDU's schedule (numpy.linalg.cholesky tried on each entry in
  turn, as DDU's gmm_fit does with torch); every held-out query's
  log-density per class from scikit-learn's GaussianMixture.score_samples
  with those parameters; and section 13 in numpy: priors N_c / N, the
  marginal logsumexp_c(log q_c + log w_c) (scipy), the per-class quantiles
  0.001 and 0.999 (numpy.quantile's default) of the marginal on each class's
  training queries, the normalised density of the held-out queries under
  their labels, and the same with the class's own log-density
  (normalize = "class").
- gmm.json: a three-cluster data set; scikit-learn's KMeans labels (the
  initialisation GaussianMixture(random_state=0) computes) and its fitted
  GaussianMixture (weights, means, covariances, n_iter_, lower_bound_, the
  held-out mean log-likelihood, score_samples of held-out rows); and a KMeans
  run from given centres (init=array, n_init=1) with its labels, centres and
  n_iter_.
- flow.json: a PyTorch RealNVP in float64 with the architecture of
  docs/density.md (standardisation, affine coupling blocks with swap, two-
  layer MLPs, tanh log-scale, diagonal Gaussian base), non-zero random
  weights, D = 5 (odd, so the halves differ); log_prob of held-out rows; the
  mean negative log-likelihood of a batch and its gradient by every
  parameter (autograd); the parameters after three torch.optim.Adam steps
  on three batches with learning rates 1e-2, 5e-3, 2e-3.

  bash scripts/install-deps.sh --peers     # python3-sklearn, -scipy, -torch
  /usr/bin/python3 tests/golden/density/make_density_golden.py

writes the three files beside this script; the seeds are fixed, so a re-run
writes the same bytes (torch's float64 CPU kernels included, checked with
md5sum on Debian 12's python3-torch 1.13.1 and python3-sklearn 1.2.1).
"""
import json
import os

import numpy as np
import scipy.linalg
import scipy.special
import sklearn
import torch
from sklearn.cluster import KMeans
from sklearn.mixture import GaussianMixture
from sklearn.mixture._gaussian_mixture import _compute_precision_cholesky

HERE = os.path.dirname(os.path.abspath(__file__))
JITTERS = [0.0, float(np.finfo(np.float64).tiny)] + [10.0 ** e for e in range(-308, 0)]


def write(name, doc):
    doc["generator"] = {"script": "tests/golden/density/make_density_golden.py",
                        "numpy": np.__version__, "sklearn": sklearn.__version__,
                        "torch": torch.__version__}
    with open(os.path.join(HERE, name), "w") as f:
        json.dump(doc, f, indent=None, separators=(",", ":"))
        f.write("\n")


def as_list(a):
    """Floats as JSON numbers; -inf (a log-density) as null."""
    a = np.asarray(a, dtype=np.float64)
    assert not np.isnan(a).any() and not np.isposinf(a).any()
    return np.where(np.isneginf(a), None, a).tolist()


def mixture(weights, means, covariances):
    """A GaussianMixture holding given parameters, as fit() would leave it."""
    g = GaussianMixture(n_components=len(weights), covariance_type="full")
    g.weights_ = np.asarray(weights, dtype=np.float64)
    g.means_ = np.asarray(means, dtype=np.float64)
    g.covariances_ = np.asarray(covariances, dtype=np.float64)
    g.precisions_cholesky_ = _compute_precision_cholesky(g.covariances_, "full")
    return g


def ddu_jitter(cov):
    for eps in JITTERS:
        try:
            np.linalg.cholesky(cov + eps * np.eye(cov.shape[0]))
            return eps
        except np.linalg.LinAlgError:
            continue
    raise RuntimeError("no jitter works")


def numpy_quantiles(values):
    return [float(np.quantile(values, 0.001)), float(np.quantile(values, 0.999))]


def gaussian_fixture():
    rng = np.random.default_rng(20261219)
    d = 6
    sizes = [400, 250, 30]
    x_parts, y_parts = [], []
    for c, n in enumerate(sizes):
        a = rng.normal(size=(d, d)) * (0.3 + 0.2 * c)
        mean = rng.normal(size=d) * 3
        part = rng.normal(size=(n, d)) @ a + mean
        if c == 2:
            part[:, 4] = 1.5  # a dead feature: a singular covariance, so DDU's jitter is needed
        x_parts.append(part.astype(np.float32))
        y_parts.append(np.full(n, c, dtype=np.int32))
    x = np.concatenate(x_parts)
    y = np.concatenate(y_parts)
    perm = rng.permutation(len(y))
    x, y = x[perm], y[perm]
    xd = x.astype(np.float64)
    # Held-out queries: 40 near training queries of random classes (labelled
    # with their class, densities inside (0, 1)), 20 far from everything.
    near = rng.integers(0, len(y), size=40)
    test = np.concatenate([xd[near] + rng.normal(size=(40, d)) * 0.05,
                           rng.normal(size=(20, d)) * 4 + xd.mean(axis=0)]).astype(np.float32)
    # Class 2's jitter is DBL_MIN (its dead feature has variance 0): a query
    # off that feature's value has log-density -inf under it (written as
    # null), so the near queries of class 2 keep the value.
    test[:40][y[near] == 2, 4] = 1.5
    test_label = np.concatenate([y[near], rng.integers(0, 3, size=20)]).astype(np.int32)
    td = test.astype(np.float64)

    classes = []
    train_log = np.empty((len(y), 3))
    test_log = np.empty((len(test), 3))
    for c in range(3):
        xc = xd[y == c]
        mean = xc.mean(axis=0)
        cov = (xc - mean).T @ (xc - mean) / len(xc)
        eps = ddu_jitter(cov)
        used = cov + eps * np.eye(d)
        g = mixture([1.0], [mean], [used])
        train_log[:, c] = g.score_samples(xd)
        test_log[:, c] = g.score_samples(td)
        classes.append({"samples": int(len(xc)), "mean": as_list(mean), "covariance": as_list(used),
                        "jitter": eps, "test_log_density": as_list(test_log[:, c])})
    n_c = np.array([c["samples"] for c in classes], dtype=np.float64)
    log_prior = np.log(n_c / n_c.sum())
    train_marginal = scipy.special.logsumexp(train_log + log_prior, axis=1)
    test_marginal = scipy.special.logsumexp(test_log + log_prior, axis=1)
    q_marginal = [numpy_quantiles(train_marginal[y == c]) for c in range(3)]
    q_class = [numpy_quantiles(train_log[y == c, c]) for c in range(3)]

    def normalise(values, q):
        return np.clip((values - q[0]) / (q[1] - q[0]), 0.0, 1.0)

    density_marginal = np.array([normalise(test_marginal[i], q_marginal[test_label[i]])
                                 for i in range(len(test))])
    density_class = np.array([normalise(test_log[i, test_label[i]], q_class[test_label[i]])
                              for i in range(len(test))])
    write("gaussian.json", {
        "dims": d, "train": {"query": as_list(x), "label": y.tolist()},
        "test": {"query": as_list(test), "label": test_label.tolist()},
        "classes": classes, "log_prior": as_list(log_prior),
        "test_marginal": as_list(test_marginal),
        "quantiles_marginal": q_marginal, "quantiles_class": q_class,
        "density_marginal": as_list(density_marginal), "density_class": as_list(density_class),
        "linear_quantile_cases": quantile_cases(rng),
    })


def quantile_cases(rng):
    cases = []
    for n in [1, 2, 3, 7, 1000, 1001, 2345]:
        v = rng.normal(size=n) * 10
        cases.append({"values": as_list(v),
                      "q": [0.001, 0.5, 0.999, 0.25],
                      "expected": [float(np.quantile(v, q)) for q in [0.001, 0.5, 0.999, 0.25]]})
    return cases


def gmm_fixture():
    rng = np.random.default_rng(7)
    d = 4
    centres = np.array([[0, 0, 0, 0], [4, 4, 0, 1], [-3, 5, 2, -2]], dtype=np.float64)
    parts = []
    for k, n in enumerate([300, 200, 150]):
        a = rng.normal(size=(d, d)) * 0.6
        parts.append(rng.normal(size=(n, d)) @ a + centres[k])
    x = np.concatenate(parts)
    x = x[rng.permutation(len(x))].astype(np.float32)
    held = np.concatenate([rng.normal(size=(80, d)) + centres[k % 3] for k in range(3)])
    held = held.astype(np.float32)
    xd, hd = x.astype(np.float64), held.astype(np.float64)
    # The k-means GaussianMixture(random_state=0) runs first (sklearn 1.2's
    # _initialize_parameters: KMeans(n_clusters, n_init=1, random_state=...)).
    km = KMeans(n_clusters=3, n_init=1, random_state=np.random.RandomState(0)).fit(xd)
    g = GaussianMixture(n_components=3, random_state=0).fit(xd)
    given = xd[[5, 17, 400]]
    lloyd = KMeans(n_clusters=3, init=given, n_init=1).fit(xd)
    # score_samples with the fitted parameters, rebuilt (the scorer alone).
    rebuilt = mixture(g.weights_, g.means_, g.covariances_)
    write("gmm.json", {
        "dims": d, "train": as_list(x), "held_out": as_list(held),
        "kmeans_labels": km.labels_.tolist(),
        "fit": {"weights": as_list(g.weights_), "means": as_list(g.means_),
                "covariances": as_list(g.covariances_), "n_iter": int(g.n_iter_),
                "converged": bool(g.converged_), "lower_bound": float(g.lower_bound_),
                "held_out_mean_log_likelihood": float(g.score(hd))},
        "held_out_score_samples": as_list(rebuilt.score_samples(hd)),
        "lloyd": {"init": as_list(given), "labels": lloyd.labels_.tolist(),
                  "centers": as_list(lloyd.cluster_centers_), "n_iter": int(lloyd.n_iter_)},
    })


class Coupling(torch.nn.Module):
    def __init__(self, d1, d2, hidden, dtype=torch.float64):
        super().__init__()
        self.d1 = d1
        self.inner = torch.nn.Linear(d1, hidden, dtype=dtype)
        self.outer = torch.nn.Linear(hidden, 2 * d2, dtype=dtype)

    def forward(self, v):
        a, b = v[:, :self.d1], v[:, self.d1:]
        out = self.outer(torch.relu(self.inner(a)))
        d2 = b.shape[1]
        s = torch.tanh(out[:, :d2])
        t = out[:, d2:]
        return torch.cat([b * torch.exp(s) + t, a], dim=1), s.sum(dim=1)


class RealNVP(torch.nn.Module):
    """docs/density.md's flow (benchmarks/density_peer.py trains it in float32)."""

    def __init__(self, d, blocks, hidden, mean, scale, dtype=torch.float64):
        super().__init__()
        self.register_buffer("mean", torch.tensor(mean, dtype=dtype))
        self.register_buffer("scale", torch.tensor(scale, dtype=dtype))
        self.blocks = torch.nn.ModuleList(Coupling(d // 2, d - d // 2, hidden, dtype) for _ in range(blocks))
        self.loc = torch.nn.Parameter(torch.zeros(d, dtype=dtype))
        self.log_sd = torch.nn.Parameter(torch.zeros(d, dtype=dtype))

    def log_prob(self, x):
        v = (x - self.mean) / self.scale
        log_det = -torch.log(self.scale).sum() * torch.ones(x.shape[0], dtype=x.dtype)
        for block in self.blocks:
            v, ld = block(v)
            log_det = log_det + ld
        base = torch.distributions.Normal(self.loc, torch.exp(self.log_sd))
        return base.log_prob(v).sum(dim=1) + log_det


def flow_parameters(model):
    """The parameters in the fixture's named, stacked arrays."""
    return {
        "w1": [b.inner.weight.detach().numpy().tolist() for b in model.blocks],
        "b1": [b.inner.bias.detach().numpy().tolist() for b in model.blocks],
        "w2": [b.outer.weight.detach().numpy().tolist() for b in model.blocks],
        "b2": [b.outer.bias.detach().numpy().tolist() for b in model.blocks],
        "loc": model.loc.detach().numpy().tolist(),
        "log_sd": model.log_sd.detach().numpy().tolist(),
    }


def flow_gradients(model):
    return {
        "w1": [b.inner.weight.grad.numpy().tolist() for b in model.blocks],
        "b1": [b.inner.bias.grad.numpy().tolist() for b in model.blocks],
        "w2": [b.outer.weight.grad.numpy().tolist() for b in model.blocks],
        "b2": [b.outer.bias.grad.numpy().tolist() for b in model.blocks],
        "loc": model.loc.grad.numpy().tolist(),
        "log_sd": model.log_sd.grad.numpy().tolist(),
    }


def flow_fixture():
    torch.manual_seed(3)
    rng = np.random.default_rng(11)
    d, blocks, hidden = 5, 3, 4
    x = rng.normal(size=(40, d)) * [1, 2, 0.5, 3, 1] + [0, 1, 2, 3, 4]
    x[:, 1] += np.sin(x[:, 0]) * 2
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    model = RealNVP(d, blocks, hidden, mean, scale)
    with torch.no_grad():  # non-zero everywhere, so that every path is tested
        for b in model.blocks:
            b.outer.weight.normal_(0, 0.3)
            b.outer.bias.normal_(0, 0.3)
        model.loc.normal_(0, 0.2)
        model.log_sd.normal_(0, 0.2)
    initial = flow_parameters(model)
    held = torch.tensor(rng.normal(size=(25, d)) * 2 + mean)
    log_prob = model.log_prob(held).detach().numpy()
    batch = torch.tensor(x[:16])
    loss = -model.log_prob(batch).mean()
    loss.backward()
    gradients = flow_gradients(model)
    model.zero_grad()
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    steps = [(x[0:16], 1e-2), (x[16:32], 5e-3), (x[32:40], 2e-3)]
    for rows, lr in steps:
        for group in optimiser.param_groups:
            group["lr"] = lr
        optimiser.zero_grad()
        (-model.log_prob(torch.tensor(rows)).mean()).backward()
        optimiser.step()
    write("flow.json", {
        "dims": d, "blocks": blocks, "hidden": hidden,
        "input_mean": as_list(mean), "input_scale": as_list(scale),
        "parameters": initial, "train": as_list(x), "held_out": held.numpy().tolist(),
        "held_out_log_prob": as_list(log_prob),
        "batch_rows": [0, 16], "batch_loss": float(loss.detach()), "batch_gradient": gradients,
        "adam": {"steps": [{"rows": [0, 16], "lr": 1e-2}, {"rows": [16, 32], "lr": 5e-3},
                           {"rows": [32, 40], "lr": 2e-3}],
                 "parameters": flow_parameters(model)},
    })


if __name__ == "__main__":
    np.seterr(over="ignore")  # the -inf log-densities of class 2 (gaussian.json)
    torch.set_num_threads(1)
    gaussian_fixture()
    gmm_fixture()
    flow_fixture()
