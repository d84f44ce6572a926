#!/usr/bin/python3
"""The nuScenes devkit's detection evaluation on a results + ground-truth
JSON pair, timed: the Python peer of `calib match` + `calib evaluate`
(benchmarks/detection_compare.sh).

    /usr/bin/python3 benchmarks/devkit_detection.py RESULTS.json GT.json [DEVKIT]

The devkit's modules come out of DEVKIT (a bare git directory or a
checkout; default the fetched mirror) with the stubs of
tests/golden/nuscenes/make_detection_golden.py. Times, in seconds, as one
JSON line on stdout: `load` (load_prediction and EvalBoxes.deserialize of
the ground truth: json.load and the boxes), `filter` (filter_eval_boxes on
both; the boxes carry ego_translation), `metrics` (DetectionEval.evaluate:
accumulate, calc_ap and calc_tp over every class and distance threshold),
and the figures (mean_ap, nd_score) to compare with calib's.
"""

import json
import os
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "golden", "nuscenes"))
import make_detection_golden as golden  # noqa: E402


def main():
    results, gt = sys.argv[1], sys.argv[2]
    devkit = sys.argv[3] if len(sys.argv) > 3 else golden.DEFAULT_DEVKIT
    root = tempfile.mkdtemp(prefix="calib-devkit-bench-")
    try:
        golden.build_environment(devkit, root)
        from nuscenes import NuScenes
        from nuscenes.eval.common.config import config_factory
        from nuscenes.eval.common.data_classes import EvalBoxes
        from nuscenes.eval.common.loaders import filter_eval_boxes, load_prediction
        from nuscenes.eval.detection.data_classes import DetectionBox
        from nuscenes.eval.detection.evaluate import DetectionEval

        cfg = config_factory("detection_cvpr_2019")
        t0 = time.perf_counter()
        pred_boxes, _ = load_prediction(results, cfg.max_boxes_per_sample, DetectionBox)
        with open(gt) as f:
            gt_boxes = EvalBoxes.deserialize(json.load(f), DetectionBox)
        assert set(pred_boxes.sample_tokens) == set(gt_boxes.sample_tokens)
        t1 = time.perf_counter()
        nusc = NuScenes({})
        pred_boxes = filter_eval_boxes(nusc, pred_boxes, cfg.class_range)
        gt_boxes = filter_eval_boxes(nusc, gt_boxes, cfg.class_range)
        t2 = time.perf_counter()
        evaluator = DetectionEval.__new__(DetectionEval)
        evaluator.cfg, evaluator.verbose = cfg, False
        evaluator.gt_boxes, evaluator.pred_boxes = gt_boxes, pred_boxes
        metrics, _ = evaluator.evaluate()
        t3 = time.perf_counter()
        summary = metrics.serialize()
        print(json.dumps({"load": t1 - t0, "filter": t2 - t1, "metrics": t3 - t2, "total": t3 - t0,
                          "predictions": len(pred_boxes.all), "mean_ap": summary["mean_ap"],
                          "nd_score": summary["nd_score"]}))
    finally:
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
