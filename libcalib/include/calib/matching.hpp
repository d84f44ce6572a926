// The nuScenes detection benchmark's matching, exactly as its devkit does it
// (DESIGN section 11; nutonomy/nuscenes-devkit, `filter_eval_boxes` and
// `accumulate`): boxes beyond their class range and ground truth with no
// points are dropped; then, per class over all samples, predictions in
// descending score each take the nearest untaken ground truth of their class
// in their sample by xy centre distance, a match when that distance is below
// the threshold.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/detections.hpp"
#include "calib/raw_boxes.hpp"

namespace calib {

// The benchmark class (index into nuscenes::DetectionClasses()) of each
// class name. A name the benchmark has not is invalid data: the message
// names `source` and lists the benchmark's names.
std::vector<int> BenchmarkClassOfLabels(const std::vector<std::string>& class_names,
                                        const std::string& source);

// The rows filter_eval_boxes keeps (but for its bike-rack filter, which
// needs the dataset's maps of racks: docs/detection-metrics.md), in order:
// hypot(ego offset x, y) below the class range (unless `class_range` is
// false), and, given `num_pts`, num_pts != 0.
std::vector<Eigen::Index> RowsEvaluated(const BoxSet& boxes, const std::vector<int>& benchmark_class,
                                        bool class_range, const Eigen::ArrayXi* num_pts = nullptr);

// The rows `rows` of `boxes` (of each array), in that order.
GroundTruth TakeRows(const GroundTruth& boxes, const std::vector<Eigen::Index>& rows);
BoxSet TakeRows(const BoxSet& boxes, const std::vector<Eigen::Index>& rows);

// One threshold's matches: per prediction the row of the ground truth it
// took, or -1, and the centre distance to it (NaN when unmatched).
struct Matches {
  Int64Array gt_row;
  Eigen::ArrayXd distance;
};

// The greedy matching of a set of predictions and ground truth (every row
// takes part: filter first), indexed once for any number of thresholds.
//
// The order is the devkit's: of one class, predictions by descending score;
// of equal scores, the one later in the devkit's list of boxes first (that
// list holds the samples in the order of their first prediction, each
// sample's boxes in row order: `sorted((score, i))[::-1]`). Each takes the
// untaken ground truth of its class and sample at the smallest distance
// sqrt(dx^2 + dy^2) (the first of equal distances, in row order), a match
// when that distance is below the threshold (strictly).
//
// Ground truth is grouped by sample and class, so each prediction scans only
// its own group; classes run in parallel. The result does not depend on the
// number of threads. The index refers to `predictions` and `ground_truth`,
// which must outlive it.
class MatchIndex {
 public:
  MatchIndex(const BoxSet& predictions, const Eigen::ArrayXd& score, const BoxSet& ground_truth,
             int num_labels);

  // Class `label`'s prediction rows in the order they are matched.
  std::span<const Eigen::Index> ClassOrder(int label) const;
  // Ground truth of class `label`.
  Eigen::Index GroundTruthCount(int label) const;

  Matches Match(double threshold) const;
  // Several thresholds at once (in parallel).
  std::vector<Matches> Match(std::span<const double> thresholds) const;

 private:
  // Per position k of order_, the ground truth of its run nearer than a
  // reach, with the distances: [begin[k], begin[k + 1]) of `at` and
  // `distance`, in run order. Offsets and rows are 32-bit (64-bit ones
  // raised `calib evaluate`'s peak memory past 1.5x of its arrays);
  // NearerThan gives std::nullopt where they do not fit.
  struct Near {
    std::vector<std::uint32_t> begin;
    std::vector<std::int32_t> at;
    std::vector<double> distance;
  };
  std::optional<Near> NearerThan(double reach) const;
  void Take(size_t k, Eigen::Index s, double distance, std::vector<std::uint8_t>& taken, Matches& out) const;
  void MatchClass(int label, double threshold, std::vector<std::uint8_t>& taken, Matches& out) const;
  void MatchClassNear(int label, double threshold, const Near& near, std::vector<std::uint8_t>& taken,
                      Matches& out) const;
  void IndexRuns(const std::vector<std::int64_t>& pred_sample_id, const std::vector<Eigen::Index>& gt_begin);

  const BoxSet& pred_;
  const BoxSet& gt_;
  int num_labels_;
  std::vector<Eigen::Index> order_;         // prediction rows by label, then in matching order
  std::vector<Eigen::Index> label_begin_;   // order_[label_begin_[c], label_begin_[c + 1]) is class c
  std::vector<Eigen::Index> gt_count_;      // per label
  // Ground truth rows sorted by (sample id, label, row), and their centres
  // and labels in that order: a prediction's candidates are one contiguous run.
  std::vector<Eigen::Index> gt_sorted_;
  std::vector<double> gt_x_, gt_y_;
  std::vector<int> gt_label_;
  // Per position k of order_: the prediction's centre and its run of
  // candidates [run_begin_[k], run_end_[k]) in gt_sorted_ (matching walks
  // order_ in sequence, so these are read in sequence).
  std::vector<double> pred_x_, pred_y_;
  std::vector<Eigen::Index> run_begin_, run_end_;
};

struct MatchOptions {
  // The distance of the detections file's labels: matched, center_dist and
  // gt are those of the matching at this threshold (metres, > 0).
  double match_distance = 2.0;
  // Drop boxes beyond their class range (the devkit's filter); false keeps
  // every box (`calib match --class-range none`).
  bool class_range = true;
  // A score of exactly 0 or 1 has no finite logit: where a prediction gives
  // no logit, the detections' logit is that of the score clipped to
  // [logit_clip, 1 - logit_clip].
  double logit_clip = 1e-12;

  bool IsValid(std::string* why) const;
};

// `calib match`'s result: a section-3 detections file's rows (one per
// prediction kept by the filters, in input order, with prediction_index),
// what detection quality needs beyond them, and the query features where
// the predictions carry them.
struct MatchedDetections {
  Detections detections;
  DetectionTruth truth;
  std::optional<QueryArray> query;
};

// Checks `raw` (class names, every row rule, at most 500 predictions per
// sample) and matches it. Invalid data is an Error with kInvalidData naming
// `source`, the dataset, the row (or sample) and the rule; invalid options a
// usage Error.
MatchedDetections MatchToDetections(const RawDetections& raw, const MatchOptions& options,
                                    const std::string& source = "input");
// The same, releasing each of `raw`'s arrays once what is kept of it is
// gathered (the input and the output are then not both held whole).
MatchedDetections MatchToDetections(RawDetections&& raw, const MatchOptions& options,
                                    const std::string& source = "input");

// The checks of MatchToDetections alone.
void CheckRawDetections(const RawDetections& raw, const std::string& source);

}  // namespace calib
