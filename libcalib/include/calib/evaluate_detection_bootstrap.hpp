// The frame bootstrap of detection quality in one evaluation (`calib
// evaluate --bootstrap` on a file with ground truth, and calib.evaluate):
// the mAP and NDS of the detector's ranking and of every artefact's on the
// evaluation's resamples, their intervals, and the paired comparisons.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/detection_bootstrap.hpp"
#include "calib/evaluate_bootstrap.hpp"
#include "calib/evaluate_detection.hpp"

namespace calib {

// The sample values of the part's ground truth (none without an input): the
// frames the resamples draw beside those of the detections
// (EvaluateBootstrap's `more_frames`), so that a frame whose objects were
// all missed is drawn too.
std::vector<std::int64_t> GroundTruthFrames(const std::optional<DetectionInput>& input);

struct DetectionBootstrapResults {
  std::vector<DetectionReplicates> replicates;  // 0 the detector, k + 1 artefacts[k]
  std::vector<DetectionIntervals> intervals;
  std::vector<DetectionComparison> comparisons;
};

// For `results` (EvaluateDetectionScores's, with an input): each ranking
// re-walked on boot's resamples (a classification artefact's scores from
// its fit at `fit_threshold`, as EvaluateDetectionScores takes them; a
// regression artefact's figures are the detector's).
DetectionBootstrapResults BootstrapDetectionScores(const DetectionResults& results,
                                                   const std::vector<const Artefact*>& artefacts,
                                                   const std::vector<std::string>& artefact_paths,
                                                   double fit_threshold, const Detections& d,
                                                   const std::vector<Eigen::Index>& rows,
                                                   const EvaluateBootstrap& boot);

}  // namespace calib
