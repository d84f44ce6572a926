#include "calib/io/detection_json.hpp"

#include <cmath>
#include <cstdio>

namespace calib::io {
namespace {

nlohmann::ordered_json Number(double v) { return std::isnan(v) ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(v); }

// The devkit's keys for its distance thresholds: str(float), "0.5", "1.0".
std::string DistanceKey(double d) {
  char text[16];
  std::snprintf(text, sizeof text, "%.1f", d);
  return text;
}

nlohmann::ordered_json TpObject(const DetectionQuality::TpErrors& e) {
  nlohmann::ordered_json o = nlohmann::ordered_json::object();
  for (int k = 0; k < nuscenes::kNumTpErrors; ++k) o[std::string(nuscenes::kTpErrorNames[static_cast<size_t>(k)])] = Number(e[static_cast<size_t>(k)]);
  return o;
}

}  // namespace

nlohmann::ordered_json DetectionQualityToJson(const DetectionQuality& q, const std::string& score_source) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  nlohmann::ordered_json label_aps = nlohmann::ordered_json::object(), mean_dist_aps = nlohmann::ordered_json::object(),
                         label_tp = nlohmann::ordered_json::object();
  const auto& classes = nuscenes::DetectionClasses();
  for (size_t c = 0; c < classes.size(); ++c) {
    const std::string name(classes[c].name);
    nlohmann::ordered_json aps = nlohmann::ordered_json::object();
    for (size_t t = 0; t < nuscenes::kDistances.size(); ++t) aps[DistanceKey(nuscenes::kDistances[t])] = Number(q.label_aps[c][t]);
    label_aps[name] = aps;
    mean_dist_aps[name] = Number(q.mean_dist_aps[c]);
    label_tp[name] = TpObject(q.label_tp_errors[c]);
  }
  out["mean_ap"] = Number(q.mean_ap);
  out["nd_score"] = Number(q.nd_score);
  out["label_aps"] = label_aps;
  out["mean_dist_aps"] = mean_dist_aps;
  out["label_tp_errors"] = label_tp;
  out["tp_errors"] = TpObject(q.tp_errors);
  out["tp_scores"] = TpObject(q.tp_scores);
  out["score"] = score_source;
  out["n_predictions"] = q.n_predictions;
  out["n_ground_truth"] = q.n_ground_truth;
  out["n_true_positives"] = q.n_true_positives;
  return out;
}

}  // namespace calib::io
