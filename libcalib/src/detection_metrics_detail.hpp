// The steps of the devkit's detection evaluation that detection_metrics.cpp
// runs on one ranking and detection_bootstrap.cpp on every resample of the
// frames: the curves at 101 recall points (DetectionMetricData), calc_ap,
// calc_tp, the TP error curves and DetectionMetrics' summaries. One copy,
// so that a resample's figures are the same arithmetic as a fresh
// evaluation's.
#pragma once

#include <array>
#include <vector>

#include "calib/detection_metrics.hpp"

namespace calib::detection_detail {

// The devkit's DetectionMetricData: the curves interpolated at 101 recall
// points.
struct MetricData {
  std::vector<double> precision, confidence;
  std::array<std::vector<double>, nuscenes::kNumTpErrors> tp;
};

// DetectionMetricData.no_predictions(): precision and confidence 0, TP
// errors 1.
MetricData NoPredictions();

// The five TP errors of prediction p matched to ground truth g at centre
// distance `distance`, in TP_METRICS order; `period` the class's orientation
// period.
std::array<double, nuscenes::kNumTpErrors> TpValues(const BoxSet& pred, Eigen::Index p, const BoxSet& gt,
                                                    Eigen::Index g, double distance, double period);

// accumulate's last step: each TP error's cumulative mean over the matches
// (in ranking order, their scores `match_conf`), interpolated at the curve's
// confidences md->confidence, into md->tp.
void TpCurves(const std::vector<double>& match_conf,
              const std::array<std::vector<double>, nuscenes::kNumTpErrors>& match_values, MetricData* md);

// Benchmark class c's figures at distance index t from its curves: AP, and
// at the TP distance the TP errors its rules keep (NaN for the others).
void StoreClassFigures(const MetricData& md, int c, int t, DetectionQuality* q);

// DetectionMetrics' summaries of the per-class figures: mean_dist_aps,
// mean_ap, tp_errors, tp_scores, nd_score.
void Summarise(DetectionQuality& q);

}  // namespace calib::detection_detail
