#include "calib/evaluate_detection.hpp"

#include "calib/error.hpp"
#include "calib/matching.hpp"

namespace calib {

std::optional<DetectionInput> MakeDetectionInput(const Detections& d, const DetectionTruth& truth,
                                                 const std::vector<Eigen::Index>& rows, Part part,
                                                 double fraction, const std::string& path,
                                                 std::string* absent_reason) {
  if (!d.mean && !d.f32.mean) {
    *absent_reason = path + " has no /detections/mean: detection quality needs the predicted boxes";
    return std::nullopt;
  }
  if (truth.score.size() != d.size() || truth.velocity.rows() != d.size() || truth.attribute.size() != d.size()) {
    ThrowInvalidData(path + ": /detections/score, velocity and attribute must have one row per detection (" +
                     std::to_string(d.size()) + "); rewrite the file with calib match");
  }
  DetectionInput in;
  in.class_names = d.class_names;
  const auto n = static_cast<Eigen::Index>(rows.size());
  BoxSet& p = in.predictions;
  p.sample.resize(n);
  p.label.resize(n);
  p.box.resize(n, kBoxDims);
  p.velocity.resize(n, 2);
  p.attribute.resize(n);
  p.ego_offset = EgoOffsetArray::Zero(n, 2);  // filtered already; unused
  in.measured_score.resize(n);
  in.score_source = d.score_calibrated ? "score_calibrated" : "score";
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index i = rows[static_cast<size_t>(k)];
    p.sample(k) = d.sample(i);
    p.label(k) = d.label(i);
    for (int c = 0; c < kBoxDims; ++c) p.box(k, c) = d.mean ? (*d.mean)(i, c) : static_cast<double>((*d.f32.mean)(i, c));
    p.velocity.row(k) = truth.velocity.row(i);
    p.attribute(k) = truth.attribute(i);
    in.measured_score(k) = d.score_calibrated ? (*d.score_calibrated)(i) : truth.score(i);
  }
  const GroundTruth& g = truth.ground_truth;
  const std::vector<Eigen::Index> gt_rows = SelectPartByValue(g.sample, d.sample, part, fraction);
  in.ground_truth = TakeRows(static_cast<const BoxSet&>(g), gt_rows);
  return in;
}

Eigen::ArrayXd ArtefactScores(const Artefact& artefact, double threshold, const Detections& d,
                              const std::vector<Eigen::Index>& rows, const std::string& path) {
  const ThresholdFit* fit = artefact.FitAt(threshold);
  if (fit == nullptr) {
    ThrowUsage("--detection-fit: " + path + " has no fit at threshold " + std::to_string(threshold));
  }
  return CalibratedConfidences(artefact, *fit, d, rows, path);
}

DetectionResults EvaluateDetectionScores(std::optional<DetectionInput> input, std::string absent_reason,
                                         const std::vector<const Artefact*>& artefacts,
                                         const std::vector<std::string>& artefact_paths, double fit_threshold,
                                         const Detections& d, const std::vector<Eigen::Index>& rows) {
  DetectionResults r;
  r.input = std::move(input);
  r.absent_reason = std::move(absent_reason);
  if (!r.input) return r;
  const DetectionInput& in = *r.input;
  r.detector = EvaluateDetectionQuality(in.predictions, in.measured_score, in.ground_truth, in.class_names);
  for (size_t k = 0; k < artefacts.size(); ++k) {
    if (artefacts[k]->task() != Task::kClassification) {
      r.artefacts.push_back(r.detector);
      continue;
    }
    const Eigen::ArrayXd scores = ArtefactScores(*artefacts[k], fit_threshold, d, rows, artefact_paths[k]);
    r.artefacts.push_back(EvaluateDetectionQuality(in.predictions, scores, in.ground_truth, in.class_names));
  }
  return r;
}

}  // namespace calib
