// Detection quality in JSON (DESIGN section 12): the `detection` member of
// `calib evaluate --json`, with the names of the devkit's
// metrics_summary.json; a figure the devkit gives as nan is null.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calib/detection_metrics.hpp"

namespace calib::io {

// {mean_ap, nd_score, label_aps {class: {"0.5", "1.0", "2.0", "4.0"}},
// mean_dist_aps, label_tp_errors {class: {trans_err, ...}}, tp_errors,
// tp_scores}, classes in the devkit's order, and beside them `score` (what
// ranked the detections) and the counts n_predictions, n_ground_truth and
// n_true_positives (at 2 m).
nlohmann::ordered_json DetectionQualityToJson(const DetectionQuality& q, const std::string& score_source);

}  // namespace calib::io
