// Detection quality in calib sweep's metrics files (DESIGN section 12): the
// `detection` member of every metrics file of a split with ground truth
// (a matched detections file's /ground_truth, or a raw source). The
// detector's figures are computed once per split and serve the uncalibrated
// job and every regression artefact (which leaves the scores alone); a
// classification artefact's confidences re-rank the detections, as `calib
// evaluate --artefact` does, at the fit of the grid's lowest threshold.
#pragma once

#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/evaluate_detection_bootstrap.hpp"

namespace calib::app {

class SplitDetectionQuality {
 public:
  // `input` nullopt: the split has no ground truth (or no boxes: `absent`
  // says why).
  SplitDetectionQuality(std::optional<DetectionInput> input, std::string absent);

  bool available() const { return input_.has_value(); }
  const std::string& absent_reason() const { return absent_; }
  // The samples of the split's ground truth (GroundTruthFrames), which the
  // bootstrap draws beside the detections' frames; empty without it.
  std::vector<std::int64_t> TruthFrames() const { return GroundTruthFrames(input_); }

  // The `detection` member of a metrics file: the detector's figures for
  // `artefact` null or a regression artefact, else those of the artefact's
  // confidences at its fit at `fit_threshold` over the split's `rows` of
  // `d`. Null where the split has no ground truth. Thread-safe.
  nlohmann::ordered_json Member(const Artefact* artefact, const std::string& artefact_path, double fit_threshold,
                                const Detections& d, const std::vector<Eigen::Index>& rows) const;

 private:
  const DetectionQuality& Detector() const;

  std::optional<DetectionInput> input_;
  std::string absent_;
  mutable std::once_flag once_;
  mutable DetectionQuality detector_;
};

}  // namespace calib::app
