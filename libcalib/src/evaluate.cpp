#include "calib/evaluate.hpp"

#include <tbb/parallel_for.h>

#include <cassert>

#include "calib/math.hpp"

namespace calib {

bool EvaluationOptions::IsValid(std::string* error) const {
  if (classification.bins < 1) {
    *error = "bins must be >= 1";
    return false;
  }
  if (!(classification.tau > 0.0)) {
    *error = "tau must be > 0";
    return false;
  }
  if (!(classification.clip >= 0.0 && classification.clip < 0.5)) {
    *error = "clip must lie in [0, 0.5)";
    return false;
  }
  return true;
}

EvaluationInput MakeEvaluationInput(const Detections& d, const std::vector<Eigen::Index>& rows) {
  EvaluationInput in;
  const auto n = static_cast<Eigen::Index>(rows.size());
  in.num_classes = d.num_classes();
  in.label.resize(n);
  in.selection_score.resize(n);
  in.confidence.resize(n);
  in.matched.resize(n);
  in.center_dist.resize(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index i = rows[static_cast<size_t>(j)];
    in.label(j) = d.label(i);
    in.selection_score(j) = math::Sigmoid(d.logit(i));
    in.confidence(j) = d.score_calibrated ? (*d.score_calibrated)(i) : in.selection_score(j);
    in.matched(j) = d.matched(i);
    in.center_dist(j) = d.center_dist(i);
  }
  if (d.score_calibrated) in.confidence_source = "score_calibrated";
  if (d.has_boxes()) {
    const BoxArray& var = d.var_calibrated ? *d.var_calibrated : *d.var;
    in.mean.emplace(n, kBoxDims);
    in.var.emplace(n, kBoxDims);
    in.gt.emplace(n, kBoxDims);
    for (Eigen::Index j = 0; j < n; ++j) {
      const Eigen::Index i = rows[static_cast<size_t>(j)];
      in.mean->row(j) = d.mean->row(i);
      in.var->row(j) = var.row(i);
      in.gt->row(j) = d.gt->row(i);
    }
    if (d.var_calibrated) in.variance_source = "var_calibrated";
  } else {
    in.regression_absent_reason = DescribeMissingBoxes(d);
  }
  return in;
}

namespace {

// Rows of each class that pass the threshold, in input order.
std::vector<std::vector<Eigen::Index>> RowsByClass(const EvaluationInput& in, double t) {
  std::vector<std::vector<Eigen::Index>> rows(static_cast<size_t>(in.num_classes));
  for (Eigen::Index i = 0; i < in.label.size(); ++i) {
    if (in.selection_score(i) >= t) rows[static_cast<size_t>(in.label(i))].push_back(i);
  }
  return rows;
}

void EvaluateClassification(const EvaluationInput& in, const std::vector<Eigen::Index>& rows,
                            const EvaluationOptions& options, ClassResult* out) {
  std::vector<double> s, d;
  std::vector<std::uint8_t> y;
  s.reserve(rows.size());
  d.reserve(rows.size());
  y.reserve(rows.size());
  for (Eigen::Index i : rows) {
    s.push_back(in.confidence(i));
    y.push_back(in.matched(i));
    d.push_back(in.center_dist(i));
  }
  ClassificationMetrics m = ComputeClassificationMetrics(s, y, d, options.classification);
  out->metrics[int(Metric::kDece)] = 100.0 * m.dece;
  out->metrics[int(Metric::kLaece)] = 100.0 * m.laece;
  out->metrics[int(Metric::kLaace)] = 100.0 * m.laace;
  out->metrics[int(Metric::kNll)] = m.nll;
  out->metrics[int(Metric::kBrier)] = m.brier;
  if (options.keep_curves) out->reliability = std::move(m.reliability);
}

void EvaluateRegression(const EvaluationInput& in, const std::vector<Eigen::Index>& tps,
                        const EvaluationOptions& options, ClassResult* out) {
  const size_t n = tps.size();
  std::vector<double> r(n), m2(n, 0.0);
  std::array<double, kBoxDims> mca{};
  for (int k = 0; k < kBoxDims; ++k) {
    for (size_t j = 0; j < n; ++j) {
      const Eigen::Index i = tps[j];
      r[j] = StandardisedResidual((*in.gt)(i, k), (*in.mean)(i, k), (*in.var)(i, k),
                                  k == kYawColumn);
      if (k < 3) m2[j] += r[j] * r[j];
    }
    CoverageCurve curve = ComputeCoverage(r, options.mca_variant);
    mca[k] = 100.0 * MiscalibrationArea(curve, options.mca_variant);
    if (options.keep_curves) out->coverage.push_back(std::move(curve));
  }
  out->metrics[int(Metric::kMcaXyz)] = (mca[0] + mca[1] + mca[2]) / 3.0;
  out->metrics[int(Metric::kMcaLwh)] = (mca[3] + mca[4] + mca[5]) / 3.0;
  out->metrics[int(Metric::kMcaYaw)] = mca[6];
  out->metrics[int(Metric::kKsXyz)] = 100.0 * KsChiSquare(m2, 3.0);
}

// Equal-weight mean of the classes' values that are present.
std::optional<double> ClassAverage(const std::vector<ClassResult>& classes, int metric) {
  double sum = 0.0;
  int count = 0;
  for (const auto& c : classes) {
    if (c.metrics[metric]) {
      sum += *c.metrics[metric];
      ++count;
    }
  }
  if (count == 0) return std::nullopt;
  return sum / count;
}

}  // namespace

ThresholdResult EvaluateThreshold(const EvaluationInput& in, double threshold,
                                  const EvaluationOptions& options) {
  ThresholdResult result;
  result.threshold = threshold;
  result.classes.resize(static_cast<size_t>(in.num_classes));
  const auto rows = RowsByClass(in, threshold);
  const bool has_boxes = in.mean && in.var && in.gt;
  for (int c = 0; c < in.num_classes; ++c) {
    ClassResult& cr = result.classes[static_cast<size_t>(c)];
    const auto& class_rows = rows[static_cast<size_t>(c)];
    std::vector<Eigen::Index> tps;
    for (Eigen::Index i : class_rows)
      if (in.matched(i)) tps.push_back(i);
    cr.n_detections = static_cast<Eigen::Index>(class_rows.size());
    cr.n_true_positives = static_cast<Eigen::Index>(tps.size());
    result.n_detections += cr.n_detections;
    result.n_true_positives += cr.n_true_positives;
    if (!class_rows.empty()) EvaluateClassification(in, class_rows, options, &cr);
    if (has_boxes && !tps.empty()) EvaluateRegression(in, tps, options, &cr);
  }
  for (int m = 0; m < kNumMetrics; ++m) result.metrics[m] = ClassAverage(result.classes, m);
  return result;
}

Evaluation Summarise(std::vector<ThresholdResult> per_threshold, int num_classes) {
  Evaluation e;
  auto mean_of = [](auto&& values_at) {
    double sum = 0.0;
    int count = 0;
    values_at([&](const std::optional<double>& v) {
      if (v) {
        sum += *v;
        ++count;
      }
    });
    return count == 0 ? std::optional<double>() : std::optional<double>(sum / count);
  };
  for (int m = 0; m < kNumMetrics; ++m) {
    e.metrics[m] = mean_of([&](auto&& add) {
      for (const auto& t : per_threshold) add(t.metrics[m]);
    });
  }
  e.class_means.resize(static_cast<size_t>(num_classes));
  for (int c = 0; c < num_classes; ++c) {
    for (int m = 0; m < kNumMetrics; ++m) {
      e.class_means[static_cast<size_t>(c)][m] = mean_of([&](auto&& add) {
        for (const auto& t : per_threshold) add(t.classes[static_cast<size_t>(c)].metrics[m]);
      });
    }
  }
  e.per_threshold = std::move(per_threshold);
  return e;
}

Evaluation Evaluate(const EvaluationInput& input, const std::vector<double>& thresholds,
                    const EvaluationOptions& options) {
  std::vector<ThresholdResult> per_threshold(thresholds.size());
  tbb::parallel_for(size_t{0}, thresholds.size(), [&](size_t k) {
    per_threshold[k] = EvaluateThreshold(input, thresholds[k], options);
  });
  return Summarise(std::move(per_threshold), input.num_classes);
}

}  // namespace calib
