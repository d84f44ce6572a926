// The evaluation protocol of DESIGN sections 4 and 5: thresholds select on the
// detector's own score, metrics are computed per predicted class and averaged
// with equal weight over the classes present, and headline figures are the
// mean over the threshold grid.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/detections.hpp"
#include "calib/metrics.hpp"

namespace calib {

enum class Metric { kDece, kLaece, kLaace, kNll, kBrier, kMcaXyz, kMcaLwh, kMcaYaw, kKsXyz };
inline constexpr int kNumMetrics = 9;
inline constexpr int kNumClassificationMetrics = 5;  // the first five
inline constexpr std::array<std::string_view, kNumMetrics> kMetricNames = {
    "dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"};
inline bool IsClassificationMetric(int m) { return m < kNumClassificationMetrics; }

// Reported units: percent for D-ECE, LaECE, LaACE, MCA and KS; nats per
// detection for NLL; a mean for Brier. std::nullopt marks a figure that
// cannot be computed (no detection, no true positive, or no box data).
using MetricValues = std::array<std::optional<double>, kNumMetrics>;

struct EvaluationOptions {
  ClassificationOptions classification;
  McaVariant mca_variant = McaVariant::kDesign;
  // Keep reliability bins and coverage curves (for plots). They cost memory
  // proportional to thresholds x classes, not to detections.
  bool keep_curves = true;
  // The metric families computed. A family left out stays std::nullopt, and
  // its curves empty, in every result; TakeFamily fills it from another
  // evaluation of the same rows. An artefact changes one family only, so
  // the other one is the detector's own, computed once (calib evaluate,
  // calib sweep) instead of once per artefact.
  bool classification_metrics = true;  // D-ECE, LaECE, LaACE, NLL, Brier
  bool regression_metrics = true;      // MCA, KS

  bool IsValid(std::string* error) const;
};

// The rows of one part, gathered once; thresholds then select from them.
struct EvaluationInput {
  int num_classes = 0;
  Eigen::ArrayXi label;
  Eigen::ArrayXd selection_score;  // sigmoid(logit): thresholds select on it
  // The confidence measured; empty means selection_score (the detector's
  // own score), which then is not held twice.
  Eigen::ArrayXd confidence;
  ByteArray matched;
  Eigen::ArrayXd center_dist;
  std::optional<BoxArray> mean, var, gt;  // var: the variances measured
  // Or, each, as float32 (taken from Detections::f32; never both).
  Float32Boxes f32;
  std::string confidence_source = "logit";   // or "score_calibrated"
  std::string variance_source = "var";       // or "var_calibrated"
  std::string regression_absent_reason;      // non-empty when no box data
};

// Gathers `rows` of `d`. Confidences are score_calibrated where the file has
// it, else sigmoid(logit); variances are var_calibrated where present.
EvaluationInput MakeEvaluationInput(const Detections& d, const std::vector<Eigen::Index>& rows);
// The same, taking the arrays of `d` instead of copying them where `rows` is
// every row in order (and freeing each column of `d` once gathered
// otherwise): the detections are then held once. Leaves `d` with its
// attributes (class_names, split...) and without its arrays.
EvaluationInput MakeEvaluationInput(Detections&& d, const std::vector<Eigen::Index>& rows);

// What artefacts applied beside an evaluation (EvaluateOnGrid's `in`) read of
// the detections: the label and, for confidence maps, the logit; the
// variances for variance maps; the ego distance and density for either.
struct ArtefactInputs {
  bool confidence_maps = false;
  bool variance_maps = false;
};
// The same as the overload above, but the columns `keep` names are copied
// and stay in `d` for the artefacts; the others are taken (or released once
// gathered), so that the detections are held once but for those.
EvaluationInput MakeEvaluationInput(Detections& d, const std::vector<Eigen::Index>& rows,
                                    const ArtefactInputs& keep);

// What an artefact replaces in an EvaluationInput at one threshold; null
// members keep the input's own.
struct EvaluationOverrides {
  const Eigen::ArrayXd* confidence = nullptr;
  const BoxArray* var = nullptr;
  // In place of `var`: the variances of the threshold's true positives alone
  // (its selected and matched rows, in input order), one row each, so that
  // an artefact's variances take the size of its true positives rather than
  // of the input. Its rows must be as many as those true positives.
  const BoxArray* true_positive_var = nullptr;
};

struct ClassResult {
  Eigen::Index n_detections = 0;
  Eigen::Index n_true_positives = 0;
  MetricValues metrics;
  std::optional<ReliabilityBins> reliability;          // keep_curves only
  std::vector<CoverageCurve> coverage;                 // 7 outputs; keep_curves only
};

struct ThresholdResult {
  double threshold = 0;
  Eigen::Index n_detections = 0;
  Eigen::Index n_true_positives = 0;
  MetricValues metrics;              // class-averaged
  std::vector<ClassResult> classes;  // indexed by class
};

struct Evaluation {
  std::vector<ThresholdResult> per_threshold;
  MetricValues metrics;                   // threshold mean of the class averages
  std::vector<MetricValues> class_means;  // per class, mean over thresholds present
};

// Metrics at one threshold.
ThresholdResult EvaluateThreshold(const EvaluationInput& input, double threshold,
                                  const EvaluationOptions& options);
// The same with calibrated confidences or variances in place of the input's
// (no copy of the input per threshold).
ThresholdResult EvaluateThreshold(const EvaluationInput& input, double threshold,
                                  const EvaluationOptions& options,
                                  const EvaluationOverrides& overrides);

// Copies one family's metrics (class-averaged and per class) and curves
// from `from` into `into`: both results of the same input and threshold
// (their threshold, class count and row counts must agree; an internal
// inconsistency, ErrorCode::kOther, otherwise).
void TakeFamily(const ThresholdResult& from, bool classification, ThresholdResult* into);

// Threshold means of already computed per-threshold results.
Evaluation Summarise(std::vector<ThresholdResult> per_threshold, int num_classes);

// Every threshold of the grid (in parallel; the result does not depend on the
// number of threads), then Summarise.
Evaluation Evaluate(const EvaluationInput& input, const std::vector<double>& thresholds,
                    const EvaluationOptions& options);

}  // namespace calib
