#include "calib/evaluate_detection_bootstrap.hpp"

#include "calib/error.hpp"

namespace calib {

std::vector<std::int64_t> GroundTruthFrames(const std::optional<DetectionInput>& input) {
  if (!input) return {};
  const Int64Array& s = input->ground_truth.sample;
  return std::vector<std::int64_t>(s.data(), s.data() + s.size());
}

DetectionBootstrapResults BootstrapDetectionScores(const DetectionResults& results,
                                                   const std::vector<const Artefact*>& artefacts,
                                                   const std::vector<std::string>& artefact_paths,
                                                   double fit_threshold, const Detections& d,
                                                   const std::vector<Eigen::Index>& rows,
                                                   const EvaluateBootstrap& boot) {
  if (!results.input || results.artefacts.size() != artefacts.size())
    throw Error(ErrorCode::kOther, "BootstrapDetectionScores: detection results of these artefacts are needed");
  const DetectionInput& in = *results.input;
  const auto replicate = [&](const Eigen::ArrayXd& score) {
    return DetectionBootstrap(in.predictions, score, in.ground_truth, in.class_names, boot.Frames())
        .Replicate(boot.Draws());
  };
  DetectionBootstrapResults out;
  out.replicates.push_back(replicate(in.measured_score));
  for (size_t k = 0; k < artefacts.size(); ++k) {
    out.replicates.push_back(artefacts[k]->task() == Task::kClassification
                                 ? replicate(ArtefactScores(*artefacts[k], fit_threshold, d, rows, artefact_paths[k]))
                                 : out.replicates.front());
  }
  std::vector<const DetectionQuality*> points = {&results.detector};
  for (const DetectionQuality& q : results.artefacts) points.push_back(&q);
  std::vector<const DetectionReplicates*> replicates;
  for (size_t k = 0; k < points.size(); ++k) {
    replicates.push_back(&out.replicates[k]);
    out.intervals.push_back(DetectionIntervalsOf(*points[k], out.replicates[k], boot.confidence(), boot.interval()));
  }
  out.comparisons = CompareDetection(artefacts, points, replicates, boot.confidence(), boot.interval());
  return out;
}

}  // namespace calib
