// Detection quality inside an evaluation (DESIGN section 12): the rows of
// one part of a detections file that `calib match` wrote, their ground
// truth, and the scores whose detection quality is measured (the
// detector's, score_calibrated, or an artefact's calibrated confidences).
// Shared by `calib evaluate` and the Python package.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/detection_metrics.hpp"
#include "calib/detections.hpp"
#include "calib/split.hpp"

namespace calib {

struct DetectionInput {
  BoxSet predictions;               // the part's detections: mean boxes, the truth's velocity and attribute
  Eigen::ArrayXd measured_score;    // score_calibrated where the file has it, else the detector's
  std::string score_source;         // "score" (the detector's, as matched) or "score_calibrated"
  BoxSet ground_truth;              // the ground truth of the part's samples
  std::vector<std::string> class_names;
};

// Gathers `rows` of `d` and the ground truth of their part (SelectPartByValue
// with the same part and fraction). Every detection of the part takes part,
// whatever the threshold grid. Returns nullopt, with the reason in
// `absent_reason`, when `d` has no mean boxes. Throws invalid data naming
// `path` when the truth's arrays do not have one row per detection.
std::optional<DetectionInput> MakeDetectionInput(const Detections& d, const DetectionTruth& truth,
                                                 const std::vector<Eigen::Index>& rows, Part part,
                                                 double fraction, const std::string& path,
                                                 std::string* absent_reason);

// The confidences of a classification artefact's fit at `threshold` for
// every row of `rows` (detection quality ranks every detection, so the map
// is applied below its threshold too).
Eigen::ArrayXd ArtefactScores(const Artefact& artefact, double threshold, const Detections& d,
                              const std::vector<Eigen::Index>& rows, const std::string& path);

// Detection quality of every score an evaluation measures: the input's
// measured score, and each artefact's (a classification artefact's
// confidences at its fit at `fit_threshold`, re-ranked; a regression
// artefact leaves the ranking, so its figures are the detector's). Empty
// (input nullopt) where the file has no ground truth or no boxes.
struct DetectionResults {
  std::optional<DetectionInput> input;
  std::string absent_reason;
  DetectionQuality detector;
  std::vector<DetectionQuality> artefacts;  // one per artefact, in order
};
DetectionResults EvaluateDetectionScores(std::optional<DetectionInput> input, std::string absent_reason,
                                         const std::vector<const Artefact*>& artefacts,
                                         const std::vector<std::string>& artefact_paths, double fit_threshold,
                                         const Detections& d, const std::vector<Eigen::Index>& rows);

}  // namespace calib
