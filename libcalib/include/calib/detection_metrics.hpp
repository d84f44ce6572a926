// Detection quality as the nuScenes detection benchmark measures it (DESIGN
// section 12; the devkit's accumulate, calc_ap, calc_tp and
// DetectionMetrics): AP per class at 0.5, 1, 2 and 4 m, mAP, the five TP
// errors at 2 m and NDS, equal to the devkit's on the same boxes and scores.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "calib/nuscenes_benchmark.hpp"
#include "calib/raw_boxes.hpp"

namespace calib {

// The figures of the devkit's metrics_summary.json, indexed by the
// benchmark's classes (nuscenes::DetectionClasses() order), distances
// (nuscenes::kDistances) and TP errors (nuscenes::kTpErrorNames). NaN where
// the devkit gives nan (traffic_cone's orientation, velocity and attribute
// errors; barrier's velocity and attribute errors).
struct DetectionQuality {
  using PerClass = std::array<double, nuscenes::kNumClasses>;
  using TpErrors = std::array<double, nuscenes::kNumTpErrors>;
  std::array<std::array<double, nuscenes::kNumDistances>, nuscenes::kNumClasses> label_aps{};
  PerClass mean_dist_aps{};
  double mean_ap = 0;
  std::array<TpErrors, nuscenes::kNumClasses> label_tp_errors{};
  TpErrors tp_errors{}, tp_scores{};
  double nd_score = 0;
  // Counts, for the terminal: boxes that took part, and true positives at 2 m.
  Eigen::Index n_predictions = 0, n_ground_truth = 0, n_true_positives = 0;
};

// The detection quality of `predictions` ranked by `score` against
// `ground_truth`, both already filtered as the devkit filters them
// (RowsEvaluated; a detections file written by `calib match` holds them so).
// Labels index `class_names`, which must be nuScenes detection names (an
// invalid-data Error otherwise); attributes index one list for both.
// Classes run in parallel; the result does not depend on the thread count.
DetectionQuality EvaluateDetectionQuality(const BoxSet& predictions, const Eigen::ArrayXd& score,
                                          const BoxSet& ground_truth,
                                          const std::vector<std::string>& class_names);

// The whole benchmark on raw input: RowsEvaluated (class ranges unless
// `class_range` is false, num_pts) and then EvaluateDetectionQuality.
DetectionQuality EvaluateRawDetectionQuality(const RawDetections& raw, bool class_range = true);

}  // namespace calib
