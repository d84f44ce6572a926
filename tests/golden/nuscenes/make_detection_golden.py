#!/usr/bin/python3
"""Golden fixtures for matching and detection quality, made by the nuScenes
devkit's own evaluation code.

    /usr/bin/python3 tests/golden/nuscenes/make_detection_golden.py [DEVKIT]

DEVKIT is the nuscenes-devkit repository: a bare git directory (the default,
/work/.mirror/nutonomy+nuscenes-devkit/repo, what the `fetch` tool brings) or
a checkout. The script copies the devkit's evaluation modules out of it into
a temporary folder, stubs what needs the dataset (NuScenes, the bike-rack
geometry, plots, tqdm) and pyquaternion (not packaged by Debian: a stub with
the maths the devkit uses, below), and runs the devkit's own functions:
DetectionBox, EvalBoxes, load_prediction (on the results file written here),
add_center_dist, filter_eval_boxes, accumulate, calc_ap, calc_tp,
DetectionEval.evaluate and DetectionMetrics.serialize.

For every scenario it writes, into tests/golden/nuscenes/data/:
  NAME.results.json   the predictions in the nuScenes results form
  NAME.gt.json        the ground truth in the devkit's serialised EvalBoxes form
  NAME.expected.json  what the devkit computed: per prediction whether it
                      survived the filters and, at each distance threshold,
                      the ground truth it matched and the distance; and
                      metrics_summary's figures (NaN -> null)

Deterministic (fixed seeds); JSON floats at full precision (repr).
"""

import importlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
DEFAULT_DEVKIT = "/work/.mirror/nutonomy+nuscenes-devkit/repo"

DEVKIT_FILES = [
    "nuscenes/eval/__init__.py",
    "nuscenes/eval/common/__init__.py",
    "nuscenes/eval/common/config.py",
    "nuscenes/eval/common/data_classes.py",
    "nuscenes/eval/common/loaders.py",
    "nuscenes/eval/common/utils.py",
    "nuscenes/eval/detection/__init__.py",
    "nuscenes/eval/detection/algo.py",
    "nuscenes/eval/detection/configs/detection_cvpr_2019.json",
    "nuscenes/eval/detection/constants.py",
    "nuscenes/eval/detection/data_classes.py",
    "nuscenes/eval/detection/evaluate.py",
    "nuscenes/eval/detection/utils.py",
]

# --- stubs ------------------------------------------------------------------

# pyquaternion's Quaternion, as far as the devkit's detection evaluation uses
# it: construction from (w, x, y, z) and rotation_matrix (quaternion_yaw).
# pyquaternion normalises (unless the squared norm is within 1e-14 of 1) and
# forms the matrix as the product of the left and right multiplication
# matrices; the same steps here.
PYQUATERNION_STUB = '''
import numpy as np

class Quaternion:
    def __init__(self, *args):
        q = args[0] if len(args) == 1 else args
        self.q = np.asarray([float(v) for v in q])

    def _sum_of_squares(self):
        return np.dot(self.q, self.q)

    def _normalise(self):
        if not abs(1.0 - self._sum_of_squares()) < 1e-14:
            n = np.sqrt(self._sum_of_squares())
            if n > 0:
                self.q = self.q / n

    def _q_matrix(self):
        w, x, y, z = self.q
        return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])

    def _q_bar_matrix(self):
        w, x, y, z = self.q
        return np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])

    @property
    def rotation_matrix(self):
        self._normalise()
        product = np.dot(self._q_matrix(), self._q_bar_matrix().conj().transpose())
        return product[1:][:, 1:]

    @property
    def inverse(self):
        ss = self._sum_of_squares()
        return Quaternion(np.hstack((self.q[0], -self.q[1:4])) / ss)
'''

# The dataset: only what add_center_dist and filter_eval_boxes ask of it,
# from the poses this script sets. No sample has annotations of bicycle racks
# (filter_eval_boxes' bike-rack filter needs the dataset's
# static_object.bicycle_rack boxes; calib leaves that filter out).
NUSCENES_STUB = '''
class NuScenes:
    def __init__(self, poses):
        self.poses = poses

    def get(self, table, token):
        if table == "sample":
            return {"token": token, "data": {"LIDAR_TOP": token}, "anns": []}
        if table == "sample_data":
            return {"token": token, "ego_pose_token": token}
        if table == "ego_pose":
            return {"token": token, "translation": list(self.poses[token])}
        raise KeyError(table)
'''

STUBS = {
    "pyquaternion/__init__.py": PYQUATERNION_STUB,
    "tqdm/__init__.py": "def tqdm(it, **kwargs):\n    return it\n",
    "nuscenes/__init__.py": NUSCENES_STUB,
    "nuscenes/utils/__init__.py": "",
    "nuscenes/utils/data_classes.py": "class Box:\n    pass\n",
    "nuscenes/utils/geometry_utils.py": "def points_in_box(*args, **kwargs):\n    raise NotImplementedError\n",
    "nuscenes/utils/splits.py": (
        "def create_splits_scenes(*a, **k):\n    raise NotImplementedError\n"
        "def get_scenes_of_custom_split(*a, **k):\n    raise NotImplementedError\n"
        "def is_predefined_split(*a, **k):\n    return True\n"),
    "nuscenes/eval/tracking/__init__.py": "",
    "nuscenes/eval/tracking/data_classes.py": (
        "class TrackingBox:\n    pass\n"
        "class TrackingConfig:\n    pass\n"),
    "nuscenes/eval/detection/render.py": (
        "def _none(*a, **k):\n    raise NotImplementedError\n"
        "class_pr_curve = class_tp_curve = dist_pr_curve = summary_plot = visualize_sample = _none\n"),
}


def devkit_show(devkit, path):
    full = "python-sdk/" + path
    if os.path.isdir(os.path.join(devkit, "python-sdk")):
        with open(os.path.join(devkit, full), "rb") as f:
            return f.read()
    return subprocess.check_output(["git", "--git-dir", devkit, "show", "HEAD:" + full])


def devkit_commit(devkit):
    git_dir = devkit if not os.path.isdir(os.path.join(devkit, ".git")) else os.path.join(devkit, ".git")
    return subprocess.check_output(["git", "--git-dir", git_dir, "rev-parse", "HEAD"]).decode().strip()


def build_environment(devkit, root):
    for path in DEVKIT_FILES:
        dest = os.path.join(root, path)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        with open(dest, "wb") as f:
            f.write(devkit_show(devkit, path))
    for path, text in STUBS.items():
        dest = os.path.join(root, path)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        with open(dest, "w") as f:
            f.write(text)
    sys.path.insert(0, root)


# --- scenarios ----------------------------------------------------------------

NAMES = ['car', 'truck', 'bus', 'trailer', 'construction_vehicle', 'pedestrian', 'motorcycle',
         'bicycle', 'traffic_cone', 'barrier']
REL_ATTRIBUTES = {
    'pedestrian': ['pedestrian.moving', 'pedestrian.sitting_lying_down', 'pedestrian.standing'],
    'bicycle': ['cycle.with_rider', 'cycle.without_rider'],
    'motorcycle': ['cycle.with_rider', 'cycle.without_rider'],
    'barrier': [], 'traffic_cone': [],
}
for _n in ['car', 'bus', 'construction_vehicle', 'trailer', 'truck']:
    REL_ATTRIBUTES[_n] = ['vehicle.moving', 'vehicle.parked', 'vehicle.stopped']
SIZES = {'car': (1.9, 4.6, 1.7), 'truck': (2.5, 6.5, 2.8), 'bus': (2.9, 11.0, 3.5),
         'trailer': (2.9, 12.0, 3.8), 'construction_vehicle': (2.8, 6.0, 3.0),
         'pedestrian': (0.7, 0.7, 1.75), 'motorcycle': (0.8, 2.1, 1.5),
         'bicycle': (0.6, 1.7, 1.3), 'traffic_cone': (0.4, 0.4, 1.0), 'barrier': (2.5, 0.5, 1.0)}


def yaw_quaternion(yaw):
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def box(name, x, y, z=0.5, yaw=0.0, size=None, velocity=(0.0, 0.0), attribute=None,
        score=None, num_pts=None, rotation=None):
    """A box dict in the devkit's serialised form (global frame)."""
    if attribute is None:
        rel = REL_ATTRIBUTES[name]
        attribute = rel[0] if rel else ''
    b = {"translation": [float(x), float(y), float(z)],
         "size": [float(v) for v in (size or SIZES[name])],
         "rotation": rotation if rotation is not None else yaw_quaternion(yaw),
         "velocity": [float(velocity[0]), float(velocity[1])],
         "detection_name": name,
         "attribute_name": attribute}
    if score is not None:
        b["detection_score"] = float(score)
    if num_pts is not None:
        b["num_pts"] = int(num_pts)
    return b


class Scenario:
    def __init__(self, name, description, class_range="cvpr_2019", pred_ego_translation=False):
        self.name = name
        self.description = description
        self.samples = []  # (token, pose, gt list, pred list)
        self.class_range = class_range
        # Whether the results carry ego_translation per box (computed as the
        # devkit's add_center_dist computes it). Without it, calib takes each
        # sample's ego position from its ground truth.
        self.pred_ego_translation = pred_ego_translation

    def sample(self, token, pose, gt, pred):
        self.samples.append((token, [float(v) for v in pose], gt, pred))
        return self


def hand_scenarios():
    out = []
    # Ties in score, within a sample and across samples: the devkit sorts
    # (score, position) pairs ascending and reverses, so of equal scores the
    # later box in the results goes first.
    s = Scenario("ties", "equal scores within and across samples compete for the same ground truth")
    s.sample("s-a", (100.0, 200.0, 0.0),
             [box("car", 110.0, 200.0, num_pts=10), box("car", 120.0, 200.0, num_pts=5)],
             [box("car", 110.75, 200.0, score=0.5), box("car", 110.25, 200.0, score=0.5),
              box("car", 120.5, 200.0, score=0.5), box("car", 121.5, 200.0, score=0.75),
              box("car", 119.0, 200.0, score=0.75)])
    s.sample("s-b", (-50.0, 10.0, 0.0),
             [box("car", -40.0, 10.0, num_pts=3)],
             [box("car", -40.5, 10.0, score=0.5), box("car", -39.0, 10.0, score=0.5),
              box("car", -30.0, 10.0, score=0.5)])
    out.append(s)

    # Class ranges: hypot(ego_translation x, y) < range, strictly; at the
    # range exactly the box is dropped.
    s = Scenario("class_range", "boxes inside, at and beyond their class ranges (50, 40, 30 m)",
                 pred_ego_translation=True)
    pose = (1000.0, -500.0, 0.0)
    gt, pred = [], []
    for name, r in [("car", 50.0), ("pedestrian", 40.0), ("barrier", 30.0), ("traffic_cone", 30.0),
                    ("bus", 50.0), ("bicycle", 40.0)]:
        for k, d in enumerate([r - 0.25, r, r + 0.25, 0.6 * r * math.sqrt(2)]):
            # along x, and on a diagonal (3-4-5 triangle) for variety
            if k == 3:
                x, y = pose[0] + 0.6 * r, pose[1] + 0.8 * r
            else:
                x, y = pose[0] + d, pose[1]
            gt.append(box(name, x, y, num_pts=4))
            pred.append(box(name, x + 0.125, y, score=0.9 - 0.01 * k))
    # a prediction inside its range matched to... nothing beyond range
    gt.append(box("car", pose[0] - 50.5, pose[1], num_pts=2))
    pred.append(box("car", pose[0] - 49.75, pose[1], score=0.6))
    s.sample("range", pose, gt, pred)
    out.append(s)

    s = Scenario("class_range_none", "the class_range scenario with every range infinite (calib match --class-range none)",
                 class_range="none", pred_ego_translation=True)
    s.samples = out[-1].samples
    out.append(s)

    # num_pts: 0 drops the ground truth, -1 (unknown) and positive keep it.
    s = Scenario("num_pts", "ground truth with num_pts 0 (dropped), -1 and positive")
    s.sample("n1", (0.0, 0.0, 0.0),
             [box("car", 10.0, 0.0, num_pts=0), box("car", 20.0, 0.0, num_pts=-1),
              box("pedestrian", 5.0, 5.0, num_pts=0), box("pedestrian", 6.0, 5.0, num_pts=1)],
             [box("car", 10.25, 0.0, score=0.9), box("car", 20.25, 0.0, score=0.8),
              box("pedestrian", 5.0, 5.25, score=0.7), box("pedestrian", 6.0, 5.25, score=0.6)])
    out.append(s)

    # Classes without ground truth (AP 0, TP errors 1) and classes without
    # predictions.
    s = Scenario("missing_classes", "truck and bus predicted without ground truth; trailer and motorcycle with ground truth, never predicted")
    s.sample("m1", (5.0, 5.0, 0.0),
             [box("car", 15.0, 5.0, num_pts=9), box("trailer", 25.0, 5.0, num_pts=9),
              box("motorcycle", 5.0, 25.0, num_pts=9)],
             [box("car", 15.5, 5.0, score=0.8), box("truck", 30.0, 5.0, score=0.7),
              box("bus", 5.0, -20.0, score=0.6)])
    s.sample("m2", (5.0, 5.0, 0.0), [box("car", 12.0, 8.0, num_pts=1)], [])
    out.append(s)

    # Barrier: orientation with period pi; no velocity or attribute error.
    # traffic_cone: no orientation, velocity or attribute error.
    s = Scenario("barrier_cone", "barrier's period-pi orientation, traffic_cone's discarded errors, pedestrian's attributes")
    gt, pred = [], []
    for k, (dyaw, off) in enumerate([(math.pi, 0.25), (0.5, 0.5), (math.pi - 0.25, 0.125), (3.0, 1.5)]):
        gt.append(box("barrier", 10.0 + 5 * k, 0.0, yaw=0.25 * k, num_pts=3, velocity=(0.5, 0.0)))
        pred.append(box("barrier", 10.0 + 5 * k + off, 0.0, yaw=0.25 * k + dyaw, score=0.9 - 0.1 * k,
                        velocity=(2.0, 1.0)))
        gt.append(box("traffic_cone", 10.0 + 5 * k, 8.0, yaw=0.1 * k, num_pts=3))
        pred.append(box("traffic_cone", 10.0 + 5 * k + off, 8.0, yaw=2.0, score=0.85 - 0.1 * k,
                        velocity=(3.0, -1.0), attribute="vehicle.moving"))
        gt.append(box("pedestrian", 10.0 + 5 * k, -8.0, yaw=0.2 * k, num_pts=3,
                      attribute=REL_ATTRIBUTES["pedestrian"][k % 3]))
        pred.append(box("pedestrian", 10.0 + 5 * k + off, -8.0, yaw=0.2 * k - dyaw, score=0.8 - 0.1 * k,
                        attribute=REL_ATTRIBUTES["pedestrian"][(k + k // 2) % 3]))
    s.sample("bc", (0.0, 0.0, 0.0), gt, pred)
    out.append(s)

    # Missing velocity (NaN) and attributes ('').
    nan = float("nan")
    s = Scenario("missing_velocity_attribute", "NaN velocities in ground truth and predictions; ground truth without attribute")
    s.sample("v1", (0.0, 0.0, 0.0),
             [box("car", 10.0, 0.0, num_pts=5, velocity=(nan, nan)),
              box("car", 20.0, 0.0, num_pts=5, velocity=(1.0, 0.0), attribute=''),
              box("car", 30.0, 0.0, num_pts=5, velocity=(1.0, 1.0)),
              box("bicycle", 10.0, 10.0, num_pts=5, velocity=(nan, nan), attribute=''),
              box("bicycle", 20.0, 10.0, num_pts=5, velocity=(nan, nan), attribute='')],
             [box("car", 10.5, 0.0, score=0.9, velocity=(1.0, 1.0)),
              box("car", 20.5, 0.0, score=0.8, velocity=(nan, nan), attribute='vehicle.parked'),
              box("car", 30.5, 0.0, score=0.7, velocity=(2.0, 1.0), attribute=''),
              box("bicycle", 10.5, 10.0, score=0.6, velocity=(0.0, 0.0), attribute='cycle.with_rider'),
              box("bicycle", 20.5, 10.0, score=0.5, velocity=(0.0, 0.0))])
    out.append(s)

    # Duplicates: the same box twice (a tie in score and distance) and a
    # near-duplicate; one ground truth, so one true positive.
    s = Scenario("duplicates", "identical and near-identical predictions of one object")
    s.sample("d1", (3.0, 4.0, 0.0),
             [box("pedestrian", 13.0, 4.0, num_pts=7), box("car", 3.0, 24.0, num_pts=7)],
             [box("pedestrian", 13.25, 4.0, score=0.7), box("pedestrian", 13.25, 4.0, score=0.7),
              box("pedestrian", 13.0, 4.5, score=0.65), box("car", 3.0, 24.5, score=0.4),
              box("car", 3.0, 24.5, score=0.4), box("car", 3.0, 24.5, score=0.9)])
    out.append(s)

    # Distances exactly at each threshold (not a match: the devkit compares
    # with <) and just under; two ground truths equidistant from one
    # prediction (the first in the list wins).
    s = Scenario("threshold_boundary", "centre distances exactly 0.5, 1, 2 and 4 m and just under; equidistant ground truth")
    gt, pred = [], []
    for k, d in enumerate([0.5, 1.0, 2.0, 4.0]):
        gt.append(box("car", 10.0 * (k + 1), 0.0, num_pts=2))
        pred.append(box("car", 10.0 * (k + 1) + d, 0.0, score=0.9 - 0.1 * k))
        gt.append(box("car", 10.0 * (k + 1), 20.0, num_pts=2))
        pred.append(box("car", 10.0 * (k + 1) + d - 2.0 ** -20, 20.0, score=0.85 - 0.1 * k))
        # 3-4-5: distance exactly 5 * d / 5 along a diagonal
        gt.append(box("pedestrian", 10.0 * (k + 1), -20.0, num_pts=2))
        pred.append(box("pedestrian", 10.0 * (k + 1) + 0.6 * d, -20.0 + 0.8 * d, score=0.5))
    gt += [box("truck", 0.0, 30.0, num_pts=1), box("truck", 2.0, 30.0, num_pts=1)]
    pred += [box("truck", 1.0, 30.0, score=0.5)]
    s.sample("t1", (0.0, 0.0, 0.0), gt, pred)
    out.append(s)

    # Scores of exactly 0 (a zero confidence in the interpolated curve marks
    # the end of recall), tilted and non-unit quaternions, a sample with
    # ground truth and no predictions.
    # ego_translation per prediction: sample z3 has no ground truth to take
    # its ego position from.
    s = Scenario("zero_scores_quaternions", "detection_score 0, tilted and unnormalised quaternions, an empty sample",
                 pred_ego_translation=True)
    s.sample("z1", (0.0, 0.0, 0.0),
             [box("car", 10.0, 0.0, num_pts=5), box("car", 20.0, 0.0, num_pts=5),
              box("car", 30.0, 0.0, num_pts=5, rotation=[0.9, 0.1, -0.2, 0.3])],
             [box("car", 10.5, 0.0, score=0.0), box("car", 20.5, 0.0, score=0.3,
                                                      rotation=[2.0, 0.0, 0.0, 1.0]),
              box("car", 30.5, 0.0, score=0.0, rotation=[0.7, 0.3, 0.1, -0.6])])
    s.sample("z2", (0.0, 0.0, 0.0), [box("car", 5.0, 5.0, num_pts=1)], [])
    s.sample("z3", (0.0, 0.0, 0.0), [], [box("car", 5.0, 5.0, score=0.2)])
    out.append(s)
    return out


def random_scenario(name, description, seed, samples, objects, round_scores=None,
                    pred_ego_translation=False):
    """Objects around a moving ego vehicle, detected with noise, with
    duplicates, wrong-class and spurious predictions and misses."""
    rng = np.random.default_rng(seed)
    s = Scenario(name, description, pred_ego_translation=pred_ego_translation)
    for k in range(samples):
        pose = (float(rng.uniform(-500, 500)), float(rng.uniform(-500, 500)), 0.0)
        gt, pred = [], []
        n = int(rng.poisson(objects))
        for _ in range(n):
            c = NAMES[int(rng.integers(0, 10))]
            r = float(rng.uniform(1, 60))
            th = float(rng.uniform(-math.pi, math.pi))
            x, y = pose[0] + r * math.cos(th), pose[1] + r * math.sin(th)
            w, l, h = SIZES[c]
            size = (w * math.exp(rng.normal(0, 0.1)), l * math.exp(rng.normal(0, 0.1)),
                    h * math.exp(rng.normal(0, 0.1)))
            yaw = float(rng.uniform(-math.pi, math.pi))
            vel = (float(rng.normal(0, 3)), float(rng.normal(0, 3)))
            if rng.uniform() < 0.1:
                vel = (float("nan"), float("nan"))
            rel = REL_ATTRIBUTES[c]
            attr = rel[int(rng.integers(0, len(rel)))] if rel and rng.uniform() > 0.05 else ''
            num_pts = 0 if rng.uniform() < 0.08 else int(rng.integers(1, 200))
            gt.append(box(c, x, y, z=float(rng.normal(1, 0.3)), yaw=yaw, size=size, velocity=vel,
                          attribute=attr, num_pts=num_pts))
            # detected with a probability falling with range
            if rng.uniform() < 0.9 - 0.01 * r:
                copies = 2 if rng.uniform() < 0.08 else 1
                for _ in range(copies):
                    pc = c if rng.uniform() > 0.07 else NAMES[int(rng.integers(0, 10))]
                    err = rng.normal(0, 0.3 + 0.02 * r, size=2)
                    prel = REL_ATTRIBUTES[pc]
                    pattr = (attr if (attr in prel and rng.uniform() < 0.8)
                             else (prel[int(rng.integers(0, len(prel)))] if prel else ''))
                    pvel = (float(rng.normal(0, 3)), float(rng.normal(0, 3)))
                    score = float(1 / (1 + math.exp(-rng.normal(1.0 - 0.03 * r, 1.5))))
                    pred.append(box(pc, x + err[0], y + err[1], z=float(rng.normal(1, 0.3)),
                                    yaw=yaw + float(rng.normal(0, 0.3)) + (math.pi if rng.uniform() < 0.1 else 0),
                                    size=tuple(v * math.exp(rng.normal(0, 0.15)) for v in size),
                                    velocity=pvel, attribute=pattr, score=score))
        for _ in range(int(rng.poisson(objects * 0.6))):
            c = NAMES[int(rng.integers(0, 10))]
            r = float(rng.uniform(1, 65))
            th = float(rng.uniform(-math.pi, math.pi))
            rel = REL_ATTRIBUTES[c]
            pred.append(box(c, pose[0] + r * math.cos(th), pose[1] + r * math.sin(th),
                            yaw=float(rng.uniform(-math.pi, math.pi)),
                            attribute=rel[int(rng.integers(0, len(rel)))] if rel else '',
                            score=float(1 / (1 + math.exp(-rng.normal(-1.5, 1.5)))),
                            velocity=(float(rng.normal(0, 3)), float(rng.normal(0, 3)))))
        order = rng.permutation(len(pred))
        pred = [pred[i] for i in order]
        if round_scores is not None:
            for b in pred:
                b["detection_score"] = round(b["detection_score"], round_scores)
        s.sample("sample-%04d" % k, pose, gt, pred)
    return s


def scenarios():
    out = hand_scenarios()
    out.append(random_scenario("random_small", "12 samples, every class, scores to 2 decimals (many ties)",
                               seed=27, samples=12, objects=12, round_scores=2))
    out.append(random_scenario("random_medium", "60 samples, every class, ego_translation given per prediction",
                               seed=2027, samples=60, objects=25, pred_ego_translation=True))
    out.append(random_scenario("random_large", "70 samples of about 40 objects",
                               seed=72, samples=70, objects=40))
    return out


# --- running the devkit -----------------------------------------------------------

def clean(o):
    if isinstance(o, dict):
        return {str(k): clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return clean(o.tolist())
    if isinstance(o, (bool, np.bool_)):
        return bool(o)
    if isinstance(o, (int, np.integer)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return v if math.isfinite(v) else None
    return o


def run_scenario(s, commit):
    from nuscenes import NuScenes
    from nuscenes.eval.common.config import config_factory
    from nuscenes.eval.common.data_classes import EvalBoxes
    from nuscenes.eval.common.loaders import add_center_dist, filter_eval_boxes, load_prediction
    from nuscenes.eval.common.utils import center_distance
    from nuscenes.eval.detection import algo
    from nuscenes.eval.detection.data_classes import DetectionBox
    from nuscenes.eval.detection.evaluate import DetectionEval

    cfg = config_factory("detection_cvpr_2019")
    if s.class_range == "none":
        cfg.class_range = {k: float("inf") for k in cfg.class_range}
    poses = {token: pose for token, pose, _, _ in s.samples}
    nusc = NuScenes(poses)

    # The inputs as files: the results in the form detectors write (read by
    # the devkit's load_prediction), the ground truth serialised by the
    # devkit's own EvalBoxes.serialize after add_center_dist.
    results = {"meta": {"use_lidar": True, "use_camera": False, "use_radar": False,
                        "use_map": False, "use_external": False},
               "results": {}}
    gt_boxes = EvalBoxes()
    for token, pose, gt, pred in s.samples:
        entries = []
        for b in pred:
            e = dict(b, sample_token=token)
            if s.pred_ego_translation:
                e["ego_translation"] = [b["translation"][i] - pose[i] for i in range(3)]
            entries.append(e)
        results["results"][token] = entries
        gt_boxes.add_boxes(token, [DetectionBox.deserialize(dict(b, sample_token=token)) for b in gt])
    results_path = os.path.join(DATA, s.name + ".results.json")
    with open(results_path, "w") as f:
        json.dump(results, f)  # NaN velocities as the NaN literal, as Python writes them
    add_center_dist(nusc, gt_boxes)
    with open(os.path.join(DATA, s.name + ".gt.json"), "w") as f:
        json.dump(gt_boxes.serialize(), f)

    pred_boxes, _ = load_prediction(results_path, cfg.max_boxes_per_sample, DetectionBox)
    assert set(pred_boxes.sample_tokens) == set(gt_boxes.sample_tokens)
    add_center_dist(nusc, pred_boxes)
    # Identity of each box before filtering: (sample, position).
    pred_key = {id(b): (t, i) for t in pred_boxes.sample_tokens for i, b in enumerate(pred_boxes[t])}
    gt_key = {id(b): (t, i) for t in gt_boxes.sample_tokens for i, b in enumerate(gt_boxes[t])}
    pred_boxes = filter_eval_boxes(nusc, pred_boxes, cfg.class_range)
    gt_boxes = filter_eval_boxes(nusc, gt_boxes, cfg.class_range)
    kept_pred = {pred_key[id(b)] for b in pred_boxes.all}
    kept_gt = {gt_key[id(b)] for b in gt_boxes.all}

    # The devkit's matches: accumulate calls velocity_l2(gt_box_match,
    # pred_box) once for each match, with the ground truth it matched.
    matches = {}
    original_velocity_l2 = algo.velocity_l2

    def recording_velocity_l2(gt_box, pred_box):
        matches[current_th][pred_key[id(pred_box)]] = (gt_key[id(gt_box)][1],
                                                        float(center_distance(gt_box, pred_box)))
        return original_velocity_l2(gt_box, pred_box)

    algo.velocity_l2 = recording_velocity_l2
    try:
        for current_th in cfg.dist_ths:
            matches[current_th] = {}
            for class_name in cfg.class_names:
                algo.accumulate(gt_boxes, pred_boxes, class_name, cfg.dist_fcn_callable, current_th)
    finally:
        algo.velocity_l2 = original_velocity_l2

    # The devkit's evaluation loop itself (DetectionEval.evaluate) on the
    # filtered boxes.
    evaluator = DetectionEval.__new__(DetectionEval)
    evaluator.cfg = cfg
    evaluator.verbose = False
    evaluator.gt_boxes = gt_boxes
    evaluator.pred_boxes = pred_boxes
    metrics, _ = evaluator.evaluate()
    summary = metrics.serialize()
    summary.pop("eval_time")
    summary.pop("cfg")

    per_pred = []
    for token, pose, gt, pred in s.samples:
        for i, _ in enumerate(pred):
            key = (token, i)
            entry = {"sample_token": token, "index": i, "kept": key in kept_pred, "match": {}}
            for th in cfg.dist_ths:
                m = matches[th].get(key)
                entry["match"][repr(float(th))] = (None if m is None else
                                                    {"gt_index": m[0], "distance": m[1]})
            per_pred.append(entry)
    per_gt = [{"sample_token": token, "index": i, "kept": (token, i) in kept_gt}
              for token, pose, gt, pred in s.samples for i, _ in enumerate(gt)]
    expected = {
        "scenario": s.name,
        "description": s.description,
        "devkit_commit": commit,
        "config": "detection_cvpr_2019" + (" with every class_range infinite" if s.class_range == "none" else ""),
        "class_range": "none" if s.class_range == "none" else "cvpr_2019",
        "ego_poses": {token: pose for token, pose, _, _ in s.samples},
        "predictions": per_pred,
        "ground_truth": per_gt,
        "metrics_summary": summary,
    }
    with open(os.path.join(DATA, s.name + ".expected.json"), "w") as f:
        json.dump(clean(expected), f, allow_nan=False, indent=1)
        f.write("\n")
    n_pred = sum(len(p) for _, _, _, p in s.samples)
    n_gt = sum(len(g) for _, _, g, _ in s.samples)
    print("%-28s %5d predictions (%5d kept) %5d ground truth (%5d kept)  mAP %.4f  NDS %.4f" %
          (s.name, n_pred, len(kept_pred), n_gt, len(kept_gt), summary["mean_ap"], summary["nd_score"]))


def main():
    devkit = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_DEVKIT
    commit = devkit_commit(devkit)
    os.makedirs(DATA, exist_ok=True)
    root = tempfile.mkdtemp(prefix="calib-devkit-")
    try:
        build_environment(devkit, root)
        importlib.invalidate_caches()
        for s in scenarios():
            run_scenario(s, commit)
    finally:
        shutil.rmtree(root)
    print("devkit %s; fixtures in %s" % (commit, DATA))


if __name__ == "__main__":
    main()
