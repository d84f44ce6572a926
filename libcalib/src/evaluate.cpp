#include "calib/evaluate.hpp"

#include <tbb/parallel_for.h>

#include <cassert>
#include <type_traits>

#include "calib/error.hpp"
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
  if (!classification_metrics && !regression_metrics) {
    *error = "at least one metric family must be computed";
    return false;
  }
  return true;
}

namespace {

bool IsEveryRow(const std::vector<Eigen::Index>& rows, Eigen::Index n) {
  if (static_cast<Eigen::Index>(rows.size()) != n) return false;
  for (size_t j = 0; j < rows.size(); ++j)
    if (rows[j] != static_cast<Eigen::Index>(j)) return false;
  return true;
}

// `source` at `rows`, moved out when `rows` is every row and `source` may be
// taken.
template <typename Array>
std::remove_cvref_t<Array> Gather(Array&& source, const std::vector<Eigen::Index>& rows,
                                  bool every_row) {
  if constexpr (!std::is_const_v<std::remove_reference_t<Array>> &&
                std::is_rvalue_reference_v<Array&&>) {
    if (every_row) return std::move(source);
  }
  const auto n = static_cast<Eigen::Index>(rows.size());
  std::remove_cvref_t<Array> out(n, source.cols());
  for (Eigen::Index c = 0; c < source.cols(); ++c)
    for (Eigen::Index j = 0; j < n; ++j) out(j, c) = source(rows[static_cast<size_t>(j)], c);
  return out;
}

// Shared by both overloads: D is `const Detections&` (copies) or
// `Detections&` whose columns may be taken and are released once gathered.
template <typename D>
EvaluationInput MakeInput(D& d, const std::vector<Eigen::Index>& rows) {
  constexpr bool take = !std::is_const_v<D>;
  auto from = [](auto& column) -> decltype(auto) {
    if constexpr (take) return std::move(column);
    else return static_cast<const std::remove_reference_t<decltype(column)>&>(column);
  };
  EvaluationInput in;
  const auto n = static_cast<Eigen::Index>(rows.size());
  const bool every_row = IsEveryRow(rows, d.size());
  in.num_classes = d.num_classes();
  in.selection_score.resize(n);
  for (Eigen::Index j = 0; j < n; ++j)
    in.selection_score(j) = math::Sigmoid(d.logit(rows[static_cast<size_t>(j)]));
  if (d.score_calibrated) {
    in.confidence = Gather(from(*d.score_calibrated), rows, every_row);
    in.confidence_source = "score_calibrated";
  }
  in.label = Gather(from(d.label), rows, every_row);
  in.matched = Gather(from(d.matched), rows, every_row);
  in.center_dist = Gather(from(d.center_dist), rows, every_row);
  if constexpr (take) {
    d.logit.resize(0);
    d.sample.resize(0);
    d.score_calibrated.reset();
  }
  if (d.has_any_boxes()) {
    // Each array in the storage it came in (float32 boxes stay float32),
    // released from `d` once gathered.
    auto box = [&](auto& target, auto& source) {
      if (!source) return;
      target = Gather(from(*source), rows, every_row);
      if constexpr (take) source.reset();
    };
    box(in.mean, d.mean);
    box(in.f32.mean, d.f32.mean);
    if (d.var_calibrated) {
      box(in.var, d.var_calibrated);
      in.variance_source = "var_calibrated";
    } else {
      box(in.var, d.var);
      box(in.f32.var, d.f32.var);
    }
    box(in.gt, d.gt);
    box(in.f32.gt, d.f32.gt);
  } else {
    in.regression_absent_reason = DescribeMissingBoxes(d);
  }
  if constexpr (take) {
    d.var.reset();
    d.f32 = Float32Boxes{};
    d.var_calibrated.reset();
    d.label.resize(0);
    d.matched.resize(0);
    d.center_dist.resize(0);
    d.ego_dist.reset();
    d.density.reset();
    d.z_dens.reset();
  }
  return in;
}

}  // namespace

EvaluationInput MakeEvaluationInput(const Detections& d, const std::vector<Eigen::Index>& rows) {
  return MakeInput(d, rows);
}

EvaluationInput MakeEvaluationInput(Detections&& d, const std::vector<Eigen::Index>& rows) {
  return MakeInput(d, rows);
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

void EvaluateClassification(const EvaluationInput& in, const Eigen::ArrayXd& confidence,
                            const std::vector<Eigen::Index>& rows,
                            const EvaluationOptions& options, ClassResult* out) {
  std::vector<double> s, d;
  std::vector<std::uint8_t> y;
  s.reserve(rows.size());
  d.reserve(rows.size());
  y.reserve(rows.size());
  for (Eigen::Index i : rows) {
    s.push_back(confidence(i));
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

// Element (i, k) of whichever storage holds a box array, as a double
// (float32 widens exactly).
double BoxAt(const std::optional<BoxArray>& wide, const std::optional<BoxArrayF>& single,
             Eigen::Index i, int k) {
  return wide ? (*wide)(i, k) : static_cast<double>((*single)(i, k));
}

void EvaluateRegression(const EvaluationInput& in, const BoxArray* var_override,
                        const std::vector<Eigen::Index>& tps,
                        const EvaluationOptions& options, ClassResult* out) {
  const size_t n = tps.size();
  std::vector<double> r(n), m2(n, 0.0);
  std::array<double, kBoxDims> mca{};
  for (int k = 0; k < kBoxDims; ++k) {
    for (size_t j = 0; j < n; ++j) {
      const Eigen::Index i = tps[j];
      const double v = var_override ? (*var_override)(i, k) : BoxAt(in.var, in.f32.var, i, k);
      r[j] = StandardisedResidual(BoxAt(in.gt, in.f32.gt, i, k), BoxAt(in.mean, in.f32.mean, i, k),
                                  v, k == kYawColumn);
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
  return EvaluateThreshold(in, threshold, options, EvaluationOverrides{});
}

ThresholdResult EvaluateThreshold(const EvaluationInput& in, double threshold,
                                  const EvaluationOptions& options,
                                  const EvaluationOverrides& overrides) {
  const Eigen::ArrayXd& confidence = overrides.confidence ? *overrides.confidence
                                     : in.confidence.size() == 0 ? in.selection_score
                                                                 : in.confidence;
  ThresholdResult result;
  result.threshold = threshold;
  result.classes.resize(static_cast<size_t>(in.num_classes));
  const auto rows = RowsByClass(in, threshold);
  const bool has_boxes = (in.mean || in.f32.mean) && (overrides.var || in.var || in.f32.var) &&
                         (in.gt || in.f32.gt);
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
    if (options.classification_metrics && !class_rows.empty())
      EvaluateClassification(in, confidence, class_rows, options, &cr);
    if (options.regression_metrics && has_boxes && !tps.empty())
      EvaluateRegression(in, overrides.var, tps, options, &cr);
  }
  for (int m = 0; m < kNumMetrics; ++m) result.metrics[m] = ClassAverage(result.classes, m);
  return result;
}

void TakeFamily(const ThresholdResult& from, bool classification, ThresholdResult* into) {
  if (from.threshold != into->threshold || from.classes.size() != into->classes.size() ||
      from.n_detections != into->n_detections || from.n_true_positives != into->n_true_positives) {
    throw Error(ErrorCode::kOther,
                "TakeFamily: the two results are not of the same rows and threshold");
  }
  const int first = classification ? 0 : kNumClassificationMetrics;
  const int last = classification ? kNumClassificationMetrics : kNumMetrics;
  for (int m = first; m < last; ++m) into->metrics[m] = from.metrics[m];
  for (size_t c = 0; c < from.classes.size(); ++c) {
    const ClassResult& source = from.classes[c];
    ClassResult& target = into->classes[c];
    for (int m = first; m < last; ++m) target.metrics[m] = source.metrics[m];
    if (classification) target.reliability = source.reliability;
    else target.coverage = source.coverage;
  }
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
