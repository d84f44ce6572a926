// Detection quality (DESIGN section 12: AP, TP errors, mAP, NDS) on every
// resample of the frames (section 14).
//
// A resample's figures are the devkit's on the resampled frames taken as
// distinct samples: a frame drawn w times becomes w samples, each with the
// frame's predictions and ground truth, placed one after the other where
// the frame stands in the devkit's list of boxes (the samples in the order
// of their first prediction, each sample's boxes in row order). The devkit
// matches a prediction only to ground truth of its own sample, in an order
// that within a sample does not depend on other samples, so every copy's
// matches are the frame's own: they are made once. A resample then walks the
// predictions of each class in the devkit's order (descending score; of
// equal scores, the later sample first, then the later row), each run of
// one frame's predictions of equal score taken w times over, counting true
// and false positives and the TP errors of the matches, with the class's
// ground truth counted w times for each frame. The walk keeps only what the
// devkit's curves read at its 101 recall points, so a resample costs a pass
// over the predictions, not a matching; its figures are the same arithmetic
// as EvaluateDetectionQuality's on the explicit copies, to the bit.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "calib/bootstrap_intervals.hpp"
#include "calib/detection_metrics.hpp"
#include "calib/resamples.hpp"

namespace calib {

// mAP and NDS of every resample, in resample order.
struct DetectionReplicates {
  std::vector<double> mean_ap, nd_score;
};

class DetectionBootstrap {
 public:
  // `predictions` ranked by `score` against `ground_truth` (as
  // EvaluateDetectionQuality takes them), matched once. Every sample value
  // of both must be a frame of `frames` (an internal Error otherwise);
  // frames.sample's order numbers the frames the weights refer to.
  DetectionBootstrap(const BoxSet& predictions, const Eigen::ArrayXd& score, const BoxSet& ground_truth,
                     const std::vector<std::string>& class_names, const FrameIndex& frames);

  // Every figure of the resample that draws frame f counts[f] times (all
  // ones: EvaluateDetectionQuality's figures). The counts of n_predictions,
  // n_ground_truth and n_true_positives are the resample's too.
  DetectionQuality Resampled(std::span<const std::int32_t> counts) const;

  // mAP and NDS of every resample of `resamples` (of as many frames as
  // `frames` has), resamples in parallel: the same bits at any thread count.
  DetectionReplicates Replicate(const Resamples& resamples) const;

  // One benchmark class: its predictions in the devkit's order, in runs of
  // one frame's equal scores, and its ground truth per frame.
  struct ClassWalk {
    bool present = false;  // the input names the class
    std::vector<std::int32_t> frame;
    std::vector<double> score;
    std::vector<std::uint8_t> matched;    // bit t: a true positive at distance t
    std::vector<std::int32_t> tp_row;     // row of tp_values for a match at 2 m, else -1
    std::vector<double> tp_values;        // nuscenes::kNumTpErrors a row
    std::vector<std::int32_t> run_begin;  // runs of equal (frame, score), then one past the last
    std::vector<std::pair<std::int32_t, std::int64_t>> ground_truth;  // (frame, boxes)
  };

 private:
  std::int64_t num_frames_ = 0;
  std::vector<ClassWalk> classes_;  // by benchmark class
};

// The intervals of mAP and NDS (IntervalKind as for the calibration
// figures); nullopt where a resample leaves a figure NaN.
struct DetectionIntervals {
  std::optional<Interval> mean_ap, nd_score;
};
DetectionIntervals DetectionIntervalsOf(const DetectionQuality& point, const DetectionReplicates& replicates,
                                        double confidence, IntervalKind kind);

// A paired comparison of mAP or NDS (`metric` "mean_ap" or "nd_score"):
// `share_a_better` is the share of resamples in which a is higher (both
// figures are scores, higher better; a tie is not better).
struct DetectionComparison {
  size_t a = 0, b = 0;  // evaluations, 0 the uncalibrated detector
  std::string metric;
  PairedValues values;
};

// The classification pairs of PairsToCompare(artefacts) (a regression
// artefact leaves the ranking, so its detection figures are the
// detector's), on mAP and NDS: points[k] and replicates[k] are evaluation
// k's, 0 the detector.
std::vector<DetectionComparison> CompareDetection(const std::vector<const Artefact*>& artefacts,
                                                  const std::vector<const DetectionQuality*>& points,
                                                  const std::vector<const DetectionReplicates*>& replicates,
                                                  double confidence, IntervalKind kind);

}  // namespace calib
