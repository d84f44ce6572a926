#include "calib/detection_metrics.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/matching.hpp"
#include "numpy_semantics.hpp"

namespace calib {
namespace {

using nuscenes::kNumClasses;
using nuscenes::kNumDistances;
using nuscenes::kNumTpErrors;
using nuscenes::kRecallPoints;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The devkit's DetectionMetricData: the curves interpolated at 101 recall
// points.
struct MetricData {
  std::vector<double> precision, confidence;
  std::array<std::vector<double>, kNumTpErrors> tp;
};

MetricData NoPredictions() {
  MetricData md;
  md.precision.assign(kRecallPoints, 0.0);
  md.confidence.assign(kRecallPoints, 0.0);
  for (auto& t : md.tp) t.assign(kRecallPoints, 1.0);
  return md;
}

// angle_diff(x, y, period) of the devkit's common/utils.py.
double AngleDiff(double x, double y, double period) {
  double diff = numpy::PythonMod(x - y + period / 2, period) - period / 2;
  if (diff > math::kPi) diff = diff - 2 * math::kPi;
  return diff;
}

// 1 - scale_iou: sizes in the devkit's (w, l, h) order, products in that order.
double ScaleError(const BoxArray& gt, Eigen::Index g, const BoxArray& pred, Eigen::Index p) {
  const double sa[3] = {gt(g, 4), gt(g, 3), gt(g, 5)};
  const double sr[3] = {pred(p, 4), pred(p, 3), pred(p, 5)};
  const double volume_annotation = sa[0] * sa[1] * sa[2];
  const double volume_result = sr[0] * sr[1] * sr[2];
  const double intersection = std::min(sa[0], sr[0]) * std::min(sa[1], sr[1]) * std::min(sa[2], sr[2]);
  const double union_volume = volume_annotation + volume_result - intersection;
  return 1 - intersection / union_volume;
}

// The five TP errors of one match, in TP_METRICS order.
std::array<double, kNumTpErrors> TpValues(const BoxSet& pred, Eigen::Index p, const BoxSet& gt,
                                          Eigen::Index g, double distance, double period) {
  const double dvx = pred.velocity(p, 0) - gt.velocity(g, 0);
  const double dvy = pred.velocity(p, 1) - gt.velocity(g, 1);
  const int gt_attribute = gt.attribute(g);
  return {distance, ScaleError(gt.box, g, pred.box, p),
          std::fabs(AngleDiff(gt.box(g, kYawColumn), pred.box(p, kYawColumn), period)),
          std::sqrt(dvx * dvx + dvy * dvy),
          gt_attribute < 0 ? kNaN : 1.0 - (gt_attribute == pred.attribute(p) ? 1.0 : 0.0)};
}

std::vector<double> Reversed(std::vector<double> v) {
  std::reverse(v.begin(), v.end());
  return v;
}

// The devkit's accumulate for one class at one threshold, from the matches
// already made; the TP errors only where `with_tp` (the 2 m threshold, the
// only one calc_tp reads).
MetricData Accumulate(const MatchIndex& index, const Matches& m, int label, const BoxSet& pred,
                      const Eigen::ArrayXd& score, const BoxSet& gt, double period, bool with_tp) {
  const Eigen::Index npos = index.GroundTruthCount(label);
  if (npos == 0) return NoPredictions();
  const std::span<const Eigen::Index> order = index.ClassOrder(label);
  const size_t n = order.size();
  std::vector<double> precision(n), recall(n), conf(n), match_conf;
  std::array<std::vector<double>, kNumTpErrors> match_values;
  double tp = 0, fp = 0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Index p = order[k];
    const Eigen::Index g = m.gt_row(p);
    if (g >= 0) {
      tp += 1;
      if (with_tp) {
        const auto values = TpValues(pred, p, gt, g, m.distance(p), period);
        for (int e = 0; e < kNumTpErrors; ++e) match_values[static_cast<size_t>(e)].push_back(values[static_cast<size_t>(e)]);
      }
      match_conf.push_back(score(p));
    } else {
      fp += 1;
    }
    precision[k] = tp / (fp + tp);
    recall[k] = tp / static_cast<double>(npos);
    conf[k] = score(p);
  }
  if (match_conf.empty()) return NoPredictions();

  MetricData md;
  const std::vector<double> recall_points = numpy::Linspace01(kRecallPoints);
  md.precision = numpy::Interp(recall_points, recall, precision, precision.front(), 0.0);
  md.confidence = numpy::Interp(recall_points, recall, conf, conf.front(), 0.0);
  if (!with_tp) return md;
  // Each error's cumulative mean, interpolated at the curve's confidences
  // (reversed: np.interp needs increasing abscissae).
  const std::vector<double> conf_ascending = Reversed(md.confidence);
  const std::vector<double> match_conf_ascending = Reversed(match_conf);
  for (int e = 0; e < kNumTpErrors; ++e) {
    const std::vector<double> cum = Reversed(numpy::CumMean(match_values[static_cast<size_t>(e)]));
    md.tp[static_cast<size_t>(e)] =
        Reversed(numpy::Interp(conf_ascending, match_conf_ascending, cum, cum.front(), cum.back()));
  }
  return md;
}

// calc_ap: the mean precision above min_precision over the recall points
// after min_recall, rescaled.
double CalcAp(const MetricData& md) {
  const auto first = static_cast<size_t>(std::lround(100 * nuscenes::kMinRecall)) + 1;
  std::vector<double> prec(md.precision.begin() + static_cast<std::ptrdiff_t>(first), md.precision.end());
  for (double& v : prec) {
    v -= nuscenes::kMinPrecision;
    if (v < 0) v = 0;
  }
  return numpy::Mean(prec.data(), prec.data() + prec.size()) / (1.0 - nuscenes::kMinPrecision);
}

// calc_tp: the mean error from after min_recall to the highest recall
// reached (the last non-zero confidence), or 1 when that is not past it.
double CalcTp(const MetricData& md, int error) {
  const auto first = static_cast<std::ptrdiff_t>(std::lround(100 * nuscenes::kMinRecall)) + 1;
  std::ptrdiff_t last = 0;
  for (std::ptrdiff_t k = static_cast<std::ptrdiff_t>(md.confidence.size()) - 1; k >= 0; --k) {
    if (md.confidence[static_cast<size_t>(k)] != 0) {
      last = k;
      break;
    }
  }
  if (last < first) return 1.0;
  const std::vector<double>& v = md.tp[static_cast<size_t>(error)];
  return numpy::Mean(v.data() + first, v.data() + last + 1);
}

double NanMean(const std::array<double, kNumClasses>& v) {
  double sum = 0;
  int count = 0;
  for (double x : v) {
    if (!std::isnan(x)) {
      sum += x;
      ++count;
    }
  }
  return count ? sum / count : kNaN;
}

// DetectionMetrics' summaries of the per-class figures.
void Summarise(DetectionQuality& q) {
  for (int c = 0; c < kNumClasses; ++c) {
    const auto& aps = q.label_aps[static_cast<size_t>(c)];
    q.mean_dist_aps[static_cast<size_t>(c)] = numpy::Mean(aps.data(), aps.data() + aps.size());
  }
  q.mean_ap = numpy::Mean(q.mean_dist_aps.data(), q.mean_dist_aps.data() + kNumClasses);
  double score_sum = 0;
  for (int e = 0; e < kNumTpErrors; ++e) {
    std::array<double, kNumClasses> per_class;
    for (int c = 0; c < kNumClasses; ++c) per_class[static_cast<size_t>(c)] = q.label_tp_errors[static_cast<size_t>(c)][static_cast<size_t>(e)];
    q.tp_errors[static_cast<size_t>(e)] = NanMean(per_class);
    // max(0.0, 1.0 - error), as Python evaluates it: NaN gives 0.
    const double s = 1.0 - q.tp_errors[static_cast<size_t>(e)];
    q.tp_scores[static_cast<size_t>(e)] = s > 0.0 ? s : 0.0;
    score_sum += q.tp_scores[static_cast<size_t>(e)];
  }
  q.nd_score = (nuscenes::kMeanApWeight * q.mean_ap + score_sum) / (nuscenes::kMeanApWeight + kNumTpErrors);
}

}  // namespace

DetectionQuality EvaluateDetectionQuality(const BoxSet& predictions, const Eigen::ArrayXd& score,
                                          const BoxSet& ground_truth,
                                          const std::vector<std::string>& class_names) {
  if (score.size() != predictions.size()) {
    throw Error(ErrorCode::kOther, "EvaluateDetectionQuality: one score per prediction is needed");
  }
  const std::vector<int> benchmark = BenchmarkClassOfLabels(class_names, "class_names");
  const int num_labels = static_cast<int>(class_names.size());
  const MatchIndex index(predictions, score, ground_truth, num_labels);
  const std::vector<Matches> matches = index.Match(nuscenes::kDistances);

  // The label of each benchmark class, or -1 when the input names it not.
  std::array<int, kNumClasses> label_of{};
  label_of.fill(-1);
  for (int l = 0; l < num_labels; ++l) label_of[static_cast<size_t>(benchmark[static_cast<size_t>(l)])] = l;

  DetectionQuality q;
  const auto& classes = nuscenes::DetectionClasses();
  tbb::parallel_for(0, kNumClasses * kNumDistances, [&](int task) {
    const int c = task / kNumDistances, t = task % kNumDistances;
    const int label = label_of[static_cast<size_t>(c)];
    const bool with_tp = t == nuscenes::kTpDistanceIndex;
    const MetricData md =
        label < 0 ? NoPredictions()
                  : Accumulate(index, matches[static_cast<size_t>(t)], label, predictions, score, ground_truth,
                               classes[static_cast<size_t>(c)].orientation_period, with_tp);
    q.label_aps[static_cast<size_t>(c)][static_cast<size_t>(t)] = CalcAp(md);
    if (!with_tp) return;
    const auto& rule = classes[static_cast<size_t>(c)];
    for (int e = 0; e < kNumTpErrors; ++e) {
      const auto error = static_cast<nuscenes::TpError>(e);
      const bool computed = (error != nuscenes::TpError::kOrientation || rule.orientation_error) &&
                            (error != nuscenes::TpError::kVelocity || rule.velocity_error) &&
                            (error != nuscenes::TpError::kAttribute || rule.attribute_error);
      q.label_tp_errors[static_cast<size_t>(c)][static_cast<size_t>(e)] = computed ? CalcTp(md, e) : kNaN;
    }
  });
  Summarise(q);
  q.n_predictions = predictions.size();
  q.n_ground_truth = ground_truth.size();
  const Matches& at_tp = matches[static_cast<size_t>(nuscenes::kTpDistanceIndex)];
  q.n_true_positives = (at_tp.gt_row >= 0).count();
  return q;
}

DetectionQuality EvaluateRawDetectionQuality(const RawDetections& raw, bool class_range) {
  const std::vector<int> benchmark = BenchmarkClassOfLabels(raw.class_names, "class_names");
  const std::vector<Eigen::Index> pred_rows = RowsEvaluated(raw.predictions, benchmark, class_range);
  const std::vector<Eigen::Index> gt_rows =
      RowsEvaluated(raw.ground_truth, benchmark, class_range, &raw.ground_truth.num_pts);
  const BoxSet pred = TakeRows(static_cast<const BoxSet&>(raw.predictions), pred_rows);
  Eigen::ArrayXd score(pred.size());
  for (Eigen::Index k = 0; k < pred.size(); ++k) score(k) = raw.predictions.score(pred_rows[static_cast<size_t>(k)]);
  const BoxSet gt = TakeRows(static_cast<const BoxSet&>(raw.ground_truth), gt_rows);
  return EvaluateDetectionQuality(pred, score, gt, raw.class_names);
}

}  // namespace calib
