#include "commands/sweep_detection.hpp"

#include <tbb/task_arena.h>

#include <sstream>

#include "calib/io/detection_json.hpp"

namespace calib::app {

SplitDetectionQuality::SplitDetectionQuality(std::optional<DetectionInput> input, std::string absent)
    : input_(std::move(input)), absent_(std::move(absent)) {}

const DetectionQuality& SplitDetectionQuality::Detector() const {
  // Isolated, as the sweep's other shared results: a thread waiting here for
  // the figures never starts another job that would wait on the same flag.
  std::call_once(once_, [&] {
    tbb::this_task_arena::isolate([&] {
      detector_ = EvaluateDetectionQuality(input_->predictions, input_->measured_score, input_->ground_truth,
                                           input_->class_names);
    });
  });
  return detector_;
}

nlohmann::ordered_json SplitDetectionQuality::Member(const Artefact* artefact, const std::string& artefact_path,
                                                     double fit_threshold, const Detections& d,
                                                     const std::vector<Eigen::Index>& rows) const {
  if (!input_) return nullptr;
  if (artefact == nullptr || artefact->task() != Task::kClassification) {
    return io::DetectionQualityToJson(Detector(), input_->score_source);
  }
  const Eigen::ArrayXd scores = ArtefactScores(*artefact, fit_threshold, d, rows, artefact_path);
  const DetectionQuality q =
      EvaluateDetectionQuality(input_->predictions, scores, input_->ground_truth, input_->class_names);
  std::ostringstream source;
  source << "artefact " << artefact_path << " at threshold " << std::to_string(fit_threshold);
  return io::DetectionQualityToJson(q, source.str());
}

}  // namespace calib::app
