"""From mmdetection3d-style results to calibrated scores and variances.

A detector's test loop gives one dict per sample (frame): numpy arrays
boxes_3d [n, 7] (x, y, z, l, w, h, yaw), scores_3d [n], labels_3d [n], and,
with Query2Uncertainty's heads, the query density [n] in [0, 1] and the box
variances [n, 7] (kappa for yaw). This script fakes such results (replace
`simulated_results` with your own), matches them to ground truth on the
calibration frames, fits calib's estimators and calibrates new frames.

    PYTHONPATH=build/python /usr/bin/python3 examples/python_mmdet3d.py
"""

import numpy as np

import calib

CLASSES = ["car", "truck", "pedestrian"]


def simulated_results(rng, frames):
    """Per-sample result dicts and ground truths of an overconfident detector
    whose errors grow where the query density is low."""
    results, truths = [], []
    for _ in range(frames):
        m = int(rng.integers(2, 8))
        gt = np.column_stack([rng.uniform(-40, 40, (m, 2)), rng.normal(0, 0.3, m),
                              rng.uniform(1, 5, (m, 3)), rng.uniform(-np.pi, np.pi, m)])
        gt_labels = rng.integers(0, len(CLASSES), m)
        n = 12
        source = rng.integers(0, m, n)
        density = rng.beta(4, 2, n)
        spread = 0.3 + 1.5 * (1 - density)
        boxes = gt[source] + rng.normal(0, 1, (n, 7)) * spread[:, None] * [1, 1, 0.2, 0.2, 0.2, 0.2, 0.1]
        boxes[:, :2] += np.where(rng.uniform(size=n) < 0.4, rng.uniform(3, 9, n), 0)[:, None]
        logit = rng.normal(1.0, 1.5, n) + 1.5 * density - 0.5
        variances = np.column_stack([np.full((n, 3), 0.2), np.full((n, 3), 0.01),
                                     np.full(n, 400.0)]) * (1 + density[:, None])
        results.append(dict(boxes_3d=boxes, scores_3d=1 / (1 + np.exp(-logit)),
                            labels_3d=gt_labels[source], density=density, variances=variances))
        truths.append(dict(gt_boxes_3d=gt, gt_labels_3d=gt_labels))
    return results, truths


def match(result, truth, tau=2.0):
    """nuScenes centre-distance matching: by descending score, each
    detection takes the nearest unmatched ground truth of its class within tau."""
    n = len(result["scores_3d"])
    matched, dist, gt_box = np.zeros(n, bool), np.full(n, np.nan), np.full((n, 7), np.nan)
    taken = np.zeros(len(truth["gt_labels_3d"]), bool)
    for i in np.argsort(-result["scores_3d"], kind="stable"):
        d = np.hypot(*(truth["gt_boxes_3d"][:, :2] - result["boxes_3d"][i, :2]).T)
        d[taken | (truth["gt_labels_3d"] != result["labels_3d"][i])] = np.inf
        j = int(np.argmin(d)) if len(d) else -1
        if j >= 0 and d[j] <= tau:
            matched[i], dist[i], gt_box[i], taken[j] = True, d[j], truth["gt_boxes_3d"][j], True
    return matched, dist, gt_box


def logit_of(scores):
    # Keep the detector's logits if you have them: a float32 sigmoid rounds to 1.0.
    s = np.clip(np.asarray(scores, dtype=float), 1e-7, 1 - 1e-7)
    return np.log(s) - np.log1p(-s)


rng = np.random.default_rng(0)
results, truths = simulated_results(rng, 600)
calibration, new = slice(0, 300), slice(300, 600)

# 1. The calibration frames as rows: predictions, their matches, the truth.
cal = results[calibration]
matches = [match(r, t) for r, t in zip(cal, truths[calibration])]
rows = {key: np.concatenate([r[key] for r in cal])
        for key in ("boxes_3d", "scores_3d", "labels_3d", "density", "variances")}
matched = np.concatenate([m[0] for m in matches])
gt_boxes = np.concatenate([m[2] for m in matches])

# 2. Fit on the rows you chose (here: every detection above a score of 0.1).
keep = rows["scores_3d"] >= 0.1
scores = calib.ConfidenceCalibrator(method="DA-PS", scope="classwise").fit(
    logit_of(rows["scores_3d"][keep]), matched[keep], label=rows["labels_3d"][keep],
    density=rows["density"][keep])
tp = keep & matched
variances = calib.VarianceCalibrator(method="DA-TS", scope="global").fit(
    rows["boxes_3d"][tp], rows["variances"][tp], gt_boxes[tp], label=rows["labels_3d"][tp],
    density=rows["density"][tp])

# 3. Calibrate new frames, sample by sample.
for r in results[new]:
    r["scores_3d_calibrated"] = scores.predict_proba(
        logit_of(r["scores_3d"]), label=r["labels_3d"], density=r["density"])
    r["variances_calibrated"] = variances.transform(
        r["variances"], label=r["labels_3d"], density=r["density"])

# 4. Measure on the new frames, before and after (calib's metrics, threshold 0.1).
frames = list(zip(results[new], truths[new]))
m = [match(r, t) for r, t in frames]
flat = {key: np.concatenate([r[key] for r, _ in frames])
        for key in ("boxes_3d", "scores_3d", "labels_3d", "density", "variances",
                    "scores_3d_calibrated", "variances_calibrated")}
test = dict(sample=np.repeat(np.arange(len(frames)), [len(r["scores_3d"]) for r, _ in frames]),
            label=flat["labels_3d"], logit=logit_of(flat["scores_3d"]),
            matched=np.concatenate([x[0] for x in m]), center_dist=np.concatenate([x[1] for x in m]),
            mean=flat["boxes_3d"], gt=np.concatenate([x[2] for x in m]), class_names=CLASSES)
before = calib.evaluate(calib.Detections(var=flat["variances"], **test), thresholds="0.1")
after = calib.evaluate(calib.Detections(var=flat["variances"], score_calibrated=flat["scores_3d_calibrated"],
                                        var_calibrated=flat["variances_calibrated"], **test),
                       thresholds="0.1")
for name in ("dece", "nll", "mca_xyz"):
    print(f"{name:8s} before {before['metrics'][name]:8.3f}   after {after['metrics'][name]:8.3f}")
