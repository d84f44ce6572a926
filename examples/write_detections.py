#!/usr/bin/python3
"""Write a calib detections file (DESIGN.md section 3, schema_version 1) with h5py.

Copy `write_detections` into your own evaluation code, fill the arrays from
your detector, and check the result with

    calib validate detections.h5

Run this file on its own to fabricate a tiny random example:

    /usr/bin/python3 examples/write_detections.py [OUT.h5] [--frames 50] [--seed 0]

See docs/writing-detections.md for what each field means and how to collect
the fields from an mmdetection3d test loop.
"""
import argparse

import h5py
import numpy as np

NUSCENES_CLASSES = [
    "car", "truck", "construction_vehicle", "bus", "trailer",
    "barrier", "motorcycle", "bicycle", "pedestrian", "traffic_cone",
]

# Dataset name -> (dtype it is stored as, number of columns or None for [N]).
REQUIRED = {
    "sample": (np.int64, None),
    "label": (np.int32, None),
    "logit": (np.float32, None),
    "matched": (np.uint8, None),
    "center_dist": (np.float32, None),
}
OPTIONAL = {
    "ego_dist": (np.float32, None),
    "density": (np.float32, None),
    "z_dens": (np.float32, None),
    "mean": (np.float32, 7),
    "var": (np.float32, 7),
    "gt": (np.float32, 7),
}


def write_detections(path, class_names, records, split="val", corruption=None, severity=None):
    """Write one split to `path`.

    records: dict of numpy arrays, one row per detection (N rows):
      sample      [N]    int64   frame index in sequence order
      label       [N]    int32   predicted class index into class_names
      logit       [N]    float   logit of the predicted class (score = sigmoid(logit))
      matched     [N]    uint8   1 = true positive under 2 m centre-distance matching
      center_dist [N]    float   BEV distance to the matched ground truth (m), NaN if unmatched
      ego_dist    [N]    float   distance from the ego vehicle to the predicted centre (m)
      density     [N]    float   per-class normalised query log-density in [0, 1]
      mean        [N,7]  float   predicted x, y, z, l, w, h (m), yaw (rad)
      var         [N,7]  float   sigma^2 of x, y, z, l, w, h (m^2); column 6 = yaw kappa
      gt          [N,7]  float   matched ground-truth box, NaN rows if unmatched
    The first five are required; leave out any optional one you do not have
    (mean, var and gt go together: regression metrics need all three).
    split: "val", "calib", "test", ...; None leaves the attribute out.
    corruption, severity: for a shifted copy, e.g. "snow", 2.
    """
    missing = [name for name in REQUIRED if name not in records]
    if missing:
        raise KeyError(f"records lacks required field(s) {missing}")
    unknown = set(records) - set(REQUIRED) - set(OPTIONAL)
    if unknown:
        raise KeyError(f"records has unknown field(s) {sorted(unknown)}")
    n = len(records["logit"])

    with h5py.File(path, "w") as f:
        # h5py stores str attributes as variable-length UTF-8 strings.
        f.attrs["schema"] = "calib.detections"
        f.attrs["schema_version"] = np.int64(1)
        f.attrs["class_names"] = np.array(class_names, dtype=h5py.string_dtype())
        if split is not None:
            f.attrs["split"] = split
        if corruption is not None:
            f.attrs["corruption"] = corruption
        if severity is not None:
            f.attrs["severity"] = np.int64(severity)

        group = f.create_group("detections")
        for name, (dtype, cols) in {**REQUIRED, **OPTIONAL}.items():
            if name not in records:
                continue
            # Store integers, not numpy bools, for `matched` (astype does it).
            data = np.asarray(records[name]).astype(dtype, copy=False)
            shape = (n,) if cols is None else (n, cols)
            if data.shape != shape:
                raise ValueError(f"{name} has shape {data.shape}, expected {shape}")
            group.create_dataset(name, data=data, compression="gzip", shuffle=True)


def fabricate(frames, rng):
    """A small random detector cache that passes `calib validate`.

    The comments say where each field comes from in a real mmdetection3d /
    PyTorch DETR-style pipeline (PETR, DETR3D, CMT, ...).
    """
    C = len(NUSCENES_CLASSES)
    per_frame = rng.poisson(8, size=frames)
    n = int(per_frame.sum())

    # sample: index of the frame in sequence order (scene, then timestamp),
    # not the data loader's (possibly shuffled or per-GPU) order.
    sample = np.repeat(np.arange(frames, dtype=np.int64), per_frame)

    # label, logit: the head's cls_scores of the last decoder layer are
    # sigmoid-focal logits [Q, C]; per query, label = argmax over classes and
    # logit = max over classes (sigmoid is monotone, so this is the logit of
    # the highest score). Take them before the decoder's top-k / score filter.
    label = rng.integers(0, C, size=n).astype(np.int32)
    logit = rng.normal(-1.0, 2.0, size=n)

    # mean: the decoded box, x, y, z (gravity centre), l, w, h in metres,
    # yaw in radians, in the ego/LiDAR frame; gt must use the same convention.
    sizes = np.array([[4.6, 1.9, 1.7], [6.9, 2.5, 2.8], [6.4, 2.8, 3.2], [11, 2.9, 3.5],
                      [12, 2.9, 3.9], [0.5, 2.5, 1.0], [2.1, 0.8, 1.5], [1.7, 0.6, 1.3],
                      [0.7, 0.7, 1.8], [0.4, 0.4, 1.1]])
    mean = np.empty((n, 7))
    r = rng.uniform(2.0, 50.0, size=n)
    theta = rng.uniform(-np.pi, np.pi, size=n)
    mean[:, 0], mean[:, 1] = r * np.cos(theta), r * np.sin(theta)
    mean[:, 2] = rng.normal(-1.0, 0.3, size=n)
    mean[:, 3:6] = sizes[label] * rng.lognormal(0.0, 0.1, size=(n, 3))
    mean[:, 6] = rng.uniform(-np.pi, np.pi, size=n)

    # var: the variance head's exp(log_var) for x, y, z, l, w, h (m^2; convert
    # from log-size or normalised space if the head was trained there), and in
    # column 6 the yaw concentration kappa of a von Mises head (or 1/sigma^2
    # for a Gaussian yaw head). Every entry must be finite and > 0.
    var = np.empty((n, 7))
    var[:, 0:3] = rng.uniform(0.05, 0.6, size=(n, 3)) ** 2
    var[:, 3:6] = (0.05 * mean[:, 3:6]) ** 2
    var[:, 6] = rng.uniform(2.0, 50.0, size=n)

    # ego_dist: norm of the predicted centre in the ego frame, here in BEV as
    # nuScenes' DetectionBox.ego_dist does (the LiDAR frame differs by the
    # sensor's mounting offset, about 1 m).
    ego_dist = np.hypot(mean[:, 0], mean[:, 1])

    # matched, center_dist, gt: nuScenes centre-distance matching per frame and
    # class, greedy by descending score, a match when the BEV centre distance
    # to the nearest free ground truth is within 2 m. Fabricated here: confident
    # detections are more often true positives, with the truth drawn around the
    # prediction from its own variances.
    matched = rng.random(n) < 1.0 / (1.0 + np.exp(-1.3 * logit))
    gt = np.full((n, 7), np.nan)
    gt[matched, 0:6] = rng.normal(mean[matched, 0:6], 1.2 * np.sqrt(var[matched, 0:6]))
    yaw = rng.vonmises(mean[matched, 6], var[matched, 6])
    gt[matched, 6] = (yaw + np.pi) % (2 * np.pi) - np.pi
    center_dist = np.hypot(gt[:, 0] - mean[:, 0], gt[:, 1] - mean[:, 1])  # NaN if unmatched
    too_far = matched & (center_dist > 2.0)  # beyond 2 m a detection is a false positive
    matched[too_far] = False
    gt[~matched] = np.nan
    center_dist[~matched] = np.nan

    # density: a per-class density estimator (e.g. a Gaussian mixture fitted on
    # training-set queries) scores the last decoder layer's query feature, and
    # log q(z) is normalised per class to [0, 1] with statistics fixed once and
    # reused for every split. Fabricated: true positives sit in denser regions.
    density = np.where(matched, rng.beta(5, 2, size=n), rng.beta(2, 3, size=n))

    return {
        "sample": sample, "label": label, "logit": logit,
        "matched": matched.astype(np.uint8), "center_dist": center_dist,
        "ego_dist": ego_dist, "density": density,
        "mean": mean, "var": var, "gt": gt,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="detections.h5", help="file to write")
    parser.add_argument("--frames", type=int, default=50, help="number of frames (samples)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    args = parser.parse_args()

    records = fabricate(args.frames, np.random.default_rng(args.seed))
    write_detections(args.out, NUSCENES_CLASSES, records, split="val")
    print(f"wrote {args.out}: {len(records['logit'])} detections over {args.frames} frames, "
          f"{int(records['matched'].sum())} true positives")


if __name__ == "__main__":
    main()
