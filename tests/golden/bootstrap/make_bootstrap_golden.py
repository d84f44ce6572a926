#!/usr/bin/python3
"""Writes the frame-bootstrap fixtures of tests/golden/bootstrap/.

From the repository root:  /usr/bin/python3 tests/golden/bootstrap/make_bootstrap_golden.py

It writes a detections file (boot.h5), three artefacts with parameters of
its own choosing (classification TS and DA-TS, regression TS, all global),
and for each case the resamples (numpy's generator: frame indices in
ascending `sample` order), every figure of every evaluation on every
resample, the percentile intervals and the paired comparisons, all computed
by bootstrap_reference.py (DESIGN.md's definitions on the literally
resampled rows). Seeds are fixed: a second run writes the same bytes.
"""

import json
import math
import os
import sys

import h5py
import numpy as np
from scipy.special import expit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bootstrap_reference as ref  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CLASSES = ["car", "truck", "construction_vehicle", "bus", "trailer", "barrier", "motorcycle", "bicycle",
           "pedestrian", "traffic_cone"]
GRID = [round(0.05 * k, 10) for k in range(1, 13)]
SPARSE_GRID = [0.1, 0.3, 0.5, 0.7, 0.97]
EDGE_GAP = 1e-9


def phi(gamma, x):
    return 1.0 + gamma * np.tanh(x)


# ---------------------------------------------------------------- artefacts
TS_T = [1.3 + 0.05 * k for k in range(len(GRID))]
DATS = [(1.2 + 0.04 * k, 0.8 - 0.1 * k) for k in range(len(GRID))]
DATS_GAMMA = 0.2
REG_T = [[1.6 - 0.1 * o + 0.02 * k for o in range(7)] for k in range(len(GRID))]
OUTPUTS = ["x", "y", "z", "l", "w", "h", "yaw"]


def ts_scores(logit, k):
    return expit(logit / TS_T[k])


def dats_scores(logit, z, k):
    t, s_t = DATS[k]
    return expit(logit / (t * phi(DATS_GAMMA, s_t * z)))


def reg_var(var, k):
    return var / np.asarray(REG_T[k])[None, :]


def fit_record(objective):
    return {"fitter": "de", "objective": objective, "settings": {}, "seed": 0, "evaluations": 1,
            "generations": 1, "objective_value": 0.0, "converged": True, "seconds": 0.0,
            "message": "parameters chosen by make_bootstrap_golden.py, not fitted"}


def artefact(task, method, gamma, fits):
    return {"schema": "calib.artefact", "schema_version": 1, "calib_version": "0.1.0", "task": task,
            "method": method, "scope": "global", "gamma": gamma, "class_names": CLASSES,
            "input": {"path": "boot.h5", "sha256": "", "part": "calib", "calib_fraction": 0.4,
                      "n_detections": 0},
            "fits": fits}


def write_artefacts():
    ts = [{"threshold": t, "n": 100, "density": {}, "global": {"params": {"T": TS_T[k]}}, "classes": {},
           "fit": fit_record("nll")} for k, t in enumerate(GRID)]
    dats = [{"threshold": t, "n": 100, "density": {}, "density_source": "z_dens",
             "global": {"params": {"T": DATS[k][0], "s_T": DATS[k][1]}}, "classes": {},
             "fit": fit_record("nll")} for k, t in enumerate(GRID)]
    reg = [{"threshold": t, "n": 100, "density": {},
            "global": {"params": {o: {"T": REG_T[k][j]} for j, o in enumerate(OUTPUTS)}}, "classes": {},
            "fit": fit_record("mca")} for k, t in enumerate(GRID)]
    for name, doc in [("cls_ts.json", artefact("classification", "TS", 0.2, ts)),
                      ("cls_dats.json", artefact("classification", "DA-TS", DATS_GAMMA, dats)),
                      ("reg_ts.json", artefact("regression", "TS", 0.3, reg))]:
        with open(os.path.join(HERE, name), "w") as f:
            json.dump(doc, f, indent=1, allow_nan=False)
            f.write("\n")


# ---------------------------------------------------------------- detections
def far_from(values, edges):
    """True where every value lies more than EDGE_GAP from every edge."""
    values = np.asarray(values, dtype=np.float64)
    return np.all(np.abs(values[:, None] - np.asarray(edges)[None, :]) > EDGE_GAP, axis=1)


def make_detections(rng):
    frames = 120
    ids = 5000 + 3 * rng.permutation(frames)
    counts = rng.poisson(12, frames) + 1
    sample = np.repeat(ids, counts)
    n = sample.size
    label = rng.choice(6, size=n, p=[0.4, 0.2, 0.15, 0.12, 0.1, 0.03])
    logit = np.minimum(rng.normal(-0.6, 1.6, n), 3.3)
    # Two rows of one frame above the sparse grid's 0.97 (logit 3.48): a
    # resample misses that frame with probability (1 - 1/120)^120 = 0.37.
    logit[np.flatnonzero(sample == ids[70])[:2]] = [3.9, 4.2]
    matched = (rng.random(n) < expit(1.2 * logit + 0.3)).astype(np.uint8)
    matched[label == 4] = 0  # trailer: detections, never a true positive
    center_dist = np.where(matched == 1, rng.uniform(0.0, 2.4, n), np.nan)
    tp = np.flatnonzero(matched == 1)
    center_dist[tp[:3]] = 0.0
    center_dist[tp[3:6]] = 2.0
    mean = np.column_stack([rng.normal(0, 10, (n, 3)), rng.uniform(1, 5, (n, 3)), rng.uniform(-np.pi, np.pi, n)])
    sigma = 0.3 * rng.uniform(0.5, 2.0, (n, 6))
    kappa = rng.uniform(2.0, 50.0, n)
    var = np.column_stack([sigma ** 2, kappa])
    gt = np.full((n, 7), np.nan)
    m = matched == 1
    gt[m, :6] = mean[m, :6] + 1.3 * sigma[m] * rng.normal(0, 1, (m.sum(), 6))
    gt[m, 6] = ref.wrap(mean[m, 6] + 0.8 * rng.normal(0, 1, m.sum()) / np.sqrt(kappa[m]))
    z = rng.normal(0, 1, n)
    order = rng.permutation(n)
    cols = dict(sample=sample, label=label, logit=logit, matched=matched, center_dist=center_dist,
                mean=mean, var=var, gt=gt, z_dens=z)
    return {k: v[order] for k, v in cols.items()}


def nudge(rng, d):
    """Moves values off every edge a last-bit difference could cross:
    scores off the thresholds and bin edges (raw and under both
    classification artefacts), residuals off the coverage bounds (raw and
    under the regression artefact), for both MCA variants."""
    thresholds = sorted(set(GRID + SPARSE_GRID))
    bins = np.arange(26) / 25.0
    bounds = np.concatenate([ref.levels_of("design")[1][1:-1], ref.levels_of("toolbox")[1][1:-1]])
    for _ in range(100):
        s = expit(d["logit"])
        ok = far_from(s, thresholds) & far_from(s, bins)
        for k in range(len(GRID)):
            ok &= far_from(ts_scores(d["logit"], k), bins) & far_from(dats_scores(d["logit"], d["z_dens"], k), bins)
        bad = ~ok
        d["logit"][bad] += rng.uniform(-1e-4, 1e-4, bad.sum())
        tp = d["matched"] == 1
        ok_r = np.ones(d["logit"].size, dtype=bool)
        for var in [d["var"]] + [reg_var(d["var"], k) for k in range(len(GRID))]:
            r = np.abs(ref.residuals(d["mean"][tp], var[tp], d["gt"][tp]))
            ok_r[np.flatnonzero(tp)] &= np.all(
                np.abs(r[:, :, None] - bounds[None, None, :]) > EDGE_GAP, axis=(1, 2))
        bad_r = ~ok_r
        d["gt"][bad_r, :6] += rng.uniform(-1e-4, 1e-4, (bad_r.sum(), 6))
        if not bad.any() and not bad_r.any():
            return
    raise SystemExit("could not move every value off the edges")


def write_h5(path, d):
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "calib.detections"
        f.attrs["schema_version"] = 1
        f.attrs["class_names"] = CLASSES
        g = f.create_group("detections")
        for k, v in d.items():
            g.create_dataset(k, data=v)


# ---------------------------------------------------------------- cases
def part_rows(sample, part, fraction):
    distinct = np.unique(sample)
    cut = math.floor(fraction * distinct.size)
    keep = distinct[:cut] if part == "calib" else distinct[cut:] if part == "test" else distinct
    return np.flatnonzero(np.isin(sample, keep))


def nan_to_none(values):
    if isinstance(values, list):
        return [nan_to_none(v) for v in values]
    return None if values is None or (isinstance(values, float) and math.isnan(values)) else float(values)


def evaluation_of(label, artefact_file, tables, frame_of_row, resamples, thresholds, variant, confidence):
    """The point figures, every resample's figures and the intervals of one
    evaluation. `tables[k]` is the table measured at threshold k (an
    artefact's outputs differ by threshold)."""
    def figures(rows_of):
        per_threshold = []
        for k, th in enumerate(thresholds):
            t = tables[k] if rows_of is None else ref.resample(tables[k], frame_of_row, rows_of)
            per_threshold.append(ref.evaluate(t, [th], variant, len(CLASSES))[0][0])
        headline = []
        for m in range(9):
            present = [row[m] for row in per_threshold if row[m] is not None]
            headline.append(float(np.mean(present)) if present else None)
        return per_threshold, headline

    point_t, point_h = figures(None)
    reps = [figures(draws) for draws in resamples]
    intervals = {"headline": [], "per_threshold": []}
    for m in range(9):
        values = [h[m] for _, h in reps]
        intervals["headline"].append(None if point_h[m] is None else ref.interval(values, confidence))
    for k in range(len(thresholds)):
        row = []
        for m in range(9):
            values = [t[k][m] for t, _ in reps]
            row.append(None if point_t[k][m] is None else ref.interval(values, confidence))
        intervals["per_threshold"].append(row)
    return {"label": label, "artefact": artefact_file,
            "point": {"per_threshold": nan_to_none(point_t), "headline": nan_to_none(point_h)},
            "replicates": {"per_threshold": [nan_to_none(t) for t, _ in reps],
                           "headline": [nan_to_none(h) for _, h in reps]},
            "intervals": intervals}


def comparison(a, b, ea, eb, metric, confidence):
    m = ref.METRICS.index(metric)
    pa, pb = ea["point"]["headline"][m], eb["point"]["headline"][m]
    out = {"a": a, "b": b, "metric": metric, "difference": None, "interval": None, "share_a_better": None}
    if pa is None or pb is None:
        return out
    ra = [h[m] for h in ea["replicates"]["headline"]]
    rb = [h[m] for h in eb["replicates"]["headline"]]
    out["difference"] = pa - pb
    if any(x is None for x in ra + rb):
        return out
    diff = [x - y for x, y in zip(ra, rb)]
    out["interval"] = ref.interval(diff, confidence)
    out["share_a_better"] = float(np.mean([x < y for x, y in zip(ra, rb)]))
    return out


def resampled_part(h5, part, replicates, rng):
    """The part's rows, its frames (ascending `sample`), each row's frame
    and `replicates` resamples of the frames (indices into `frames`)."""
    g = h5["detections"]
    rows = part_rows(g["sample"][:], part, 0.4)
    sample = g["sample"][:][rows]
    frames = np.unique(sample)
    frame_of_row = np.searchsorted(frames, sample)
    return rows, frames, frame_of_row, rng.integers(0, frames.size, size=(replicates, frames.size))


def case_test_part(h5, rng):
    thresholds, variant, confidence = GRID, "design", 0.9
    g = h5["detections"]
    rows, frames, frame_of_row, resamples = resampled_part(h5, "test", 40, rng)
    logit = g["logit"][:][rows]
    z = g["z_dens"][:][rows]
    var = g["var"][:][rows]
    own = ref.table(h5, rows)
    evaluations = [
        evaluation_of("uncalibrated", None, [own] * len(thresholds), frame_of_row, resamples, thresholds,
                      variant, confidence),
        evaluation_of("cls TS global", "cls_ts.json",
                      [ref.table(h5, rows, score=ts_scores(logit, k)) for k in range(len(thresholds))],
                      frame_of_row, resamples, thresholds, variant, confidence),
        evaluation_of("cls DA-TS global g=0.2", "cls_dats.json",
                      [ref.table(h5, rows, score=dats_scores(logit, z, k)) for k in range(len(thresholds))],
                      frame_of_row, resamples, thresholds, variant, confidence),
        evaluation_of("reg TS global", "reg_ts.json",
                      [ref.table(h5, rows, var=reg_var(var, k)) for k in range(len(thresholds))],
                      frame_of_row, resamples, thresholds, variant, confidence),
    ]
    by_label = {e["label"]: e for e in evaluations}
    comparisons = []
    pairs = [("cls TS global", "uncalibrated", ref.METRICS[:5]),
             ("cls DA-TS global g=0.2", "uncalibrated", ref.METRICS[:5]),
             ("reg TS global", "uncalibrated", ref.METRICS[5:]),
             ("cls DA-TS global g=0.2", "cls TS global", ref.METRICS[:5])]
    for a, b, metrics in pairs:
        for metric in metrics:
            comparisons.append(comparison(a, b, by_label[a], by_label[b], metric, confidence))
    return {"name": "test_part", "part": "test", "calib_fraction": 0.4, "thresholds": thresholds,
            "mca_variant": variant, "confidence": confidence, "frames": frames.tolist(),
            "resamples": resamples.tolist(), "evaluations": evaluations, "comparisons": comparisons}


def case_sparse_all(h5, rng):
    thresholds, variant, confidence, replicates = SPARSE_GRID, "toolbox", 0.95, 30
    rows, frames, frame_of_row, resamples = resampled_part(h5, "all", replicates, rng)
    own = ref.table(h5, rows)
    evaluations = [evaluation_of("uncalibrated", None, [own] * len(thresholds), frame_of_row, resamples,
                                 thresholds, variant, confidence)]
    top = evaluations[0]["replicates"]["per_threshold"]
    missing = sum(1 for t in top if t[-1][0] is None)
    assert 0 < missing < replicates, f"0.97 should be undefined in some resamples, not all: {missing}"
    return {"name": "sparse_all", "part": "all", "calib_fraction": 0.4, "thresholds": thresholds,
            "mca_variant": "uncertainty-toolbox", "confidence": confidence, "frames": frames.tolist(),
            "resamples": resamples.tolist(), "evaluations": evaluations, "comparisons": []}


def quantile_cases():
    """numpy.quantile (method "linear") at the quantiles calib's intervals
    take, (1 - c) / 2 and (1 + c) / 2, and a few others, on sorted values."""
    rng = np.random.default_rng(3)
    arrays = {"one": [3.25], "two": [1.0, 2.5], "ties_40": np.round(rng.normal(0, 1, 40), 1).tolist(),
              "normal_1000": rng.normal(5, 2, 1000).tolist(), "normal_199": rng.normal(0, 1e-3, 199).tolist()}
    qs = []
    for c in [0.95, 0.9, 0.5, 0.99]:
        qs += [(1.0 - c) / 2.0, (1.0 + c) / 2.0]
    qs += [0.0, 0.5, 1.0]
    cases = []
    for name, values in arrays.items():
        values = sorted(values)
        cases.append({"name": name, "sorted": values, "q": qs,
                      "expected": [float(np.quantile(np.asarray(values), q)) for q in qs]})
    return cases


def main():
    rng = np.random.default_rng(20291)
    d = make_detections(rng)
    nudge(rng, d)
    write_h5(os.path.join(HERE, "boot.h5"), d)
    write_artefacts()
    with h5py.File(os.path.join(HERE, "boot.h5"), "r") as h5:
        cases = [case_test_part(h5, np.random.default_rng(7)), case_sparse_all(h5, np.random.default_rng(8))]
    doc = {"description": "frame-bootstrap replicates of boot.h5 by bootstrap_reference.py (README.md)",
           "file": "boot.h5", "cases": cases, "quantile_cases": quantile_cases()}
    with open(os.path.join(HERE, "bootstrap_cases.json"), "w") as f:
        json.dump(doc, f, allow_nan=False)
        f.write("\n")
    json.load(open(os.path.join(HERE, "bootstrap_cases.json")))


if __name__ == "__main__":
    main()
