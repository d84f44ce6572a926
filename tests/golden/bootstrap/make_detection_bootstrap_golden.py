#!/usr/bin/python3
"""Golden fixtures of detection quality (mAP, NDS) on resamples of the frames,
made by the nuScenes devkit itself on the resampled frames written out.

    /usr/bin/python3 tests/golden/bootstrap/make_detection_bootstrap_golden.py [DEVKIT]

From the repository root. DEVKIT as for tests/golden/nuscenes/
make_detection_golden.py (whose devkit environment, stubs and scenarios this
script reuses): the default is /work/.mirror/nutonomy+nuscenes-devkit/repo.

For each case it writes, into tests/golden/bootstrap/detection/, the
predictions as a nuScenes results file (each box with a `logit` and a
`z_dens` beside its detection_score) and the ground truth in the devkit's
serialised form, and into detection_cases.json the frames (the sample tokens
that keep a prediction or a ground-truth box after the devkit's filters, in
the results' order: calib's sample values ascending), resamples of them
(numpy's generator), and per evaluation (the detector's scores, and the
DA-TS artefact det_dats.json's) the devkit's mAP and NDS on every resample,
their percentile intervals and the paired comparisons.

A resample is taken literally: each frame drawn w times becomes w samples
(token#0, token#1, ...) holding copies of its filtered predictions and
ground truth, the copies one after the other where the frame stands in the
results; the devkit's DetectionEval.evaluate then runs on those boxes.
Deterministic (fixed seeds); floats at full precision.
"""

import copy
import importlib
import json
import math
import os
import shutil
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "detection")
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "nuscenes"))
import make_detection_golden as mdg  # noqa: E402

CONFIDENCE = 0.9
THRESHOLD = 0.1
DATS_T, DATS_S, DATS_GAMMA = 1.3, 0.8, 0.2
LOGIT_CLIP = 1e-6
# The class order calib reads a results file in (the devkit's
# DETECTION_NAMES), which an artefact applied to it must name.
CALIB_NAMES = ["car", "truck", "construction_vehicle", "bus", "trailer", "barrier", "motorcycle", "bicycle",
               "pedestrian", "traffic_cone"]


def dats_score(logit, z):
    return 1.0 / (1.0 + np.exp(-logit / (DATS_T * (1.0 + DATS_GAMMA * np.tanh(DATS_S * z)))))


def write_artefact():
    doc = {"schema": "calib.artefact", "schema_version": 1, "calib_version": "0.1.0",
           "task": "classification", "method": "DA-TS", "scope": "global", "gamma": DATS_GAMMA,
           "class_names": CALIB_NAMES,
           "input": {"path": "", "sha256": "", "part": "calib", "calib_fraction": 0.4, "n_detections": 0},
           "fits": [{"threshold": THRESHOLD, "n": 100, "density": {}, "density_source": "z_dens",
                     "global": {"params": {"T": DATS_T, "s_T": DATS_S}}, "classes": {},
                     "fit": {"fitter": "de", "objective": "nll", "settings": {}, "seed": 0, "evaluations": 1,
                             "generations": 1, "objective_value": 0.0, "converged": True, "seconds": 0.0,
                             "message": "parameters chosen by make_detection_bootstrap_golden.py, not fitted"}}]}
    with open(os.path.join(OUT, "det_dats.json"), "w") as f:
        json.dump(doc, f, indent=1, allow_nan=False)
        f.write("\n")


def cases():
    by_name = {s.name: s for s in mdg.scenarios()}
    rounded = mdg.random_scenario("random_medium_rounded",
                                  "random_medium's objects with scores to 1 decimal: ties across frames and rows",
                                  seed=2027, samples=60, objects=25, round_scores=1, pred_ego_translation=True)
    return [(by_name["random_small"], 30, 11), (by_name["random_medium"], 25, 12), (rounded, 25, 13),
            (by_name["zero_scores_quaternions"], 20, 14)]


def write_inputs(s, rng):
    """The results file (with logit and z_dens per box) and the ground
    truth, as make_detection_golden.run_scenario writes them."""
    from nuscenes import NuScenes
    from nuscenes.eval.common.data_classes import EvalBoxes
    from nuscenes.eval.common.loaders import add_center_dist
    from nuscenes.eval.detection.data_classes import DetectionBox

    nusc = NuScenes({token: pose for token, pose, _, _ in s.samples})
    results = {"meta": {"use_lidar": True, "use_camera": False, "use_radar": False, "use_map": False,
                        "use_external": False}, "results": {}}
    gt_boxes = EvalBoxes()
    for token, pose, gt, pred in s.samples:
        entries = []
        for b in pred:
            e = dict(b, sample_token=token)
            p = min(max(b["detection_score"], LOGIT_CLIP), 1 - LOGIT_CLIP)
            e["logit"] = math.log(p) - math.log1p(-p)
            e["z_dens"] = float(rng.normal())
            if s.pred_ego_translation:
                e["ego_translation"] = [b["translation"][i] - pose[i] for i in range(3)]
            entries.append(e)
        results["results"][token] = entries
        gt_boxes.add_boxes(token, [DetectionBox.deserialize(dict(b, sample_token=token)) for b in gt])
    paths = {"results": s.name + ".results.json", "gt": s.name + ".gt.json"}
    with open(os.path.join(OUT, paths["results"]), "w") as f:
        json.dump(results, f)
    add_center_dist(nusc, gt_boxes)
    with open(os.path.join(OUT, paths["gt"]), "w") as f:
        json.dump(gt_boxes.serialize(), f)
    return nusc, results, paths


def filtered_boxes(nusc, path, gt_path, results):
    """The devkit's filtered boxes; each prediction keeps its results entry
    (`entry`) for the artefact's scores."""
    from nuscenes.eval.common.config import config_factory
    from nuscenes.eval.common.data_classes import EvalBoxes
    from nuscenes.eval.common.loaders import add_center_dist, filter_eval_boxes, load_prediction
    from nuscenes.eval.detection.data_classes import DetectionBox

    cfg = config_factory("detection_cvpr_2019")
    pred, _ = load_prediction(path, cfg.max_boxes_per_sample, DetectionBox)
    for token in pred.sample_tokens:
        for b, entry in zip(pred[token], results["results"][token]):
            b.entry = entry
    add_center_dist(nusc, pred)
    with open(gt_path) as f:
        gt = EvalBoxes.deserialize(json.load(f), DetectionBox)
    return cfg, filter_eval_boxes(nusc, pred, cfg.class_range), filter_eval_boxes(nusc, gt, cfg.class_range)


def copies(boxes, tokens, counts, scores=None):
    """EvalBoxes of the resample: frame tokens[f] drawn counts[f] times."""
    from nuscenes.eval.common.data_classes import EvalBoxes
    out = EvalBoxes()
    for f, token in enumerate(tokens):
        for c in range(int(counts[f])):
            name = "%s#%d" % (token, c)
            boxes_here = []
            for k, b in enumerate(boxes[token]):
                b2 = copy.copy(b)
                b2.sample_token = name
                if scores is not None:
                    b2.detection_score = scores[token][k]
                boxes_here.append(b2)
            out.add_boxes(name, boxes_here)
    return out


def devkit_figures(cfg, pred, gt):
    from nuscenes.eval.detection.evaluate import DetectionEval
    evaluator = DetectionEval.__new__(DetectionEval)
    evaluator.cfg = cfg
    evaluator.verbose = False
    evaluator.gt_boxes = gt
    evaluator.pred_boxes = pred
    metrics, _ = evaluator.evaluate()
    return float(metrics.mean_ap), float(metrics.nd_score)


def interval(values):
    v = np.sort(np.asarray(values, dtype=np.float64))
    return [float(np.quantile(v, (1 - CONFIDENCE) / 2)), float(np.quantile(v, (1 + CONFIDENCE) / 2))]


def run_case(s, replicates, seed):
    rng = np.random.default_rng(seed)
    nusc, results, paths = write_inputs(s, rng)
    cfg, pred, gt = filtered_boxes(nusc, os.path.join(OUT, paths["results"]), os.path.join(OUT, paths["gt"]),
                                   results)
    tokens = [t for t in results["results"] if len(pred[t]) > 0 or len(gt[t]) > 0]
    # The artefact's scores of the kept boxes.
    dats = {t: [float(dats_score(np.float64(b.entry["logit"]), np.float64(b.entry["z_dens"]))) for b in pred[t]]
            for t in tokens}
    resamples = rng.integers(0, len(tokens), size=(replicates, len(tokens)))
    evaluations = []
    for label, scores in [("uncalibrated", None), ("cls DA-TS global g=0.2", dats)]:
        ones = np.ones(len(tokens), dtype=np.int64)
        point = devkit_figures(cfg, copies(pred, tokens, ones, scores), copies(gt, tokens, ones))
        reps = []
        for draws in resamples:
            counts = np.bincount(draws, minlength=len(tokens))
            reps.append(devkit_figures(cfg, copies(pred, tokens, counts, scores), copies(gt, tokens, counts)))
        reps = np.asarray(reps)
        evaluations.append({"label": label, "point": {"mean_ap": point[0], "nd_score": point[1]},
                            "replicates": {"mean_ap": reps[:, 0].tolist(), "nd_score": reps[:, 1].tolist()},
                            "intervals": {"mean_ap": interval(reps[:, 0]), "nd_score": interval(reps[:, 1])}})
    comparisons = []
    a, b = evaluations[1], evaluations[0]
    for metric in ("mean_ap", "nd_score"):
        diff = np.asarray(a["replicates"][metric]) - np.asarray(b["replicates"][metric])
        comparisons.append({"a": a["label"], "b": b["label"], "metric": metric,
                            "difference": a["point"][metric] - b["point"][metric], "interval": interval(diff),
                            "share_a_better": float(np.mean(diff > 0))})
    print("%-26s %3d frames, %3d resamples: mAP %.4f [%.4f, %.4f]" %
          (s.name, len(tokens), replicates, evaluations[0]["point"]["mean_ap"],
           *evaluations[0]["intervals"]["mean_ap"]))
    return {"name": s.name, "description": s.description, **paths, "thresholds": [THRESHOLD],
            "artefact": "det_dats.json", "confidence": CONFIDENCE, "frames": tokens,
            "resamples": resamples.tolist(), "evaluations": evaluations, "comparisons": comparisons}


def main():
    devkit = sys.argv[1] if len(sys.argv) > 1 else mdg.DEFAULT_DEVKIT
    commit = mdg.devkit_commit(devkit)
    os.makedirs(OUT, exist_ok=True)
    root = tempfile.mkdtemp(prefix="calib-devkit-")
    try:
        mdg.build_environment(devkit, root)
        importlib.invalidate_caches()
        write_artefact()
        out = {"devkit_commit": commit, "cases": [run_case(s, b, seed) for s, b, seed in cases()]}
    finally:
        shutil.rmtree(root)
    with open(os.path.join(OUT, "detection_cases.json"), "w") as f:
        json.dump(out, f, allow_nan=False, indent=1)
        f.write("\n")
    print("devkit %s; fixtures in %s" % (commit, OUT))


if __name__ == "__main__":
    main()
