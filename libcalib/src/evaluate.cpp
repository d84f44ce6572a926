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

// The rows i with score(i) >= t, in order, compacted without a branch.
std::vector<Eigen::Index> RowsAtOrAbove(const Eigen::ArrayXd& score, double t) {
  std::vector<Eigen::Index> rows(static_cast<size_t>(score.size()));
  size_t n = 0;
  for (Eigen::Index i = 0; i < score.size(); ++i) {
    rows[n] = i;
    n += score(i) >= t;
  }
  rows.resize(n);
  return rows;
}

// What one threshold's metrics read, class by class, each class's rows in
// input order: its selected detections' confidence, outcome and centre
// distance, and its true positives' box columns. A class's rows are spread
// over the whole input, so the columns are gathered for all classes in one
// pass each (a gather per class read every column once per class: 27 % of
// an evaluation on the default data's test part).
struct ClassColumns {
  std::vector<double> confidence, center_dist;
  std::vector<std::uint8_t> matched;
  Eigen::Index n_detections = 0;
  // True positives: gt - mean and var of each output, as doubles (the
  // standardised residual reads only the difference).
  std::array<Eigen::ArrayXd, kBoxDims> residual, var;
  Eigen::Index n_true_positives = 0;
};

// Column k of `value(row)` at `rows` into each class's `member` column, in
// the order of `rows`.
template <typename Value>
void GatherColumn(const Value& value, int k, const std::vector<Eigen::Index>& rows,
                  const std::vector<int>& row_class,
                  std::array<Eigen::ArrayXd, kBoxDims> ClassColumns::*member,
                  std::vector<ClassColumns>* classes, std::vector<Eigen::Index>* next) {
  std::fill(next->begin(), next->end(), Eigen::Index{0});
  for (size_t j = 0; j < rows.size(); ++j) {
    const auto c = static_cast<size_t>(row_class[j]);
    ((*classes)[c].*member)[static_cast<size_t>(k)]((*next)[c]++) = value(rows[j]);
  }
}

// Calls f(array) with whichever storage holds a box array (float32 widens
// exactly when read as a double), so that it is settled once a column.
template <typename F>
void WithBoxes(const std::optional<BoxArray>& wide, const std::optional<BoxArrayF>& single,
               const F& f) {
  if (wide) f(*wide);
  else f(*single);
}

void GatherTruePositives(const EvaluationInput& in, const BoxArray* var_override,
                         const std::vector<Eigen::Index>& rows, const std::vector<int>& row_class,
                         std::vector<ClassColumns>* classes) {
  for (ClassColumns& c : *classes) {
    for (auto& column : c.residual) column.resize(c.n_true_positives);
    for (auto& column : c.var) column.resize(c.n_true_positives);
  }
  std::vector<Eigen::Index> next(classes->size());
  for (int k = 0; k < kBoxDims; ++k) {
    WithBoxes(in.gt, in.f32.gt, [&](const auto& gt) {
      WithBoxes(in.mean, in.f32.mean, [&](const auto& mean) {
        // gt - mu in double, as StandardisedResidual computes it.
        GatherColumn(
            [&](Eigen::Index i) { return static_cast<double>(gt(i, k)) - static_cast<double>(mean(i, k)); },
            k, rows, row_class, &ClassColumns::residual, classes, &next);
      });
    });
    const auto gather_var = [&](const auto& var) {
      GatherColumn([&](Eigen::Index i) { return static_cast<double>(var(i, k)); }, k, rows,
                   row_class, &ClassColumns::var, classes, &next);
    };
    if (var_override != nullptr) gather_var(*var_override);
    else WithBoxes(in.var, in.f32.var, gather_var);
  }
}

std::vector<ClassColumns> SelectedColumns(const EvaluationInput& in, double t,
                                          const Eigen::ArrayXd& confidence, bool classification,
                                          bool boxes, const BoxArray* var_override) {
  std::vector<ClassColumns> classes(static_cast<size_t>(in.num_classes));
  // The selected rows and then their true positives, each compacted without
  // a branch (a row's selection and match follow no pattern a branch
  // predictor could learn: they were most of this function's time).
  // The true positives' rows are listed only when their boxes are read.
  const std::vector<Eigen::Index> selected = RowsAtOrAbove(in.selection_score, t);
  std::vector<Eigen::Index> tp_rows(boxes ? selected.size() : 0);
  std::vector<int> tp_class(boxes ? selected.size() : 0);
  size_t num_tps = 0;
  for (Eigen::Index i : selected) {
    const int label = in.label(i);
    ClassColumns& c = classes[static_cast<size_t>(label)];
    ++c.n_detections;
    if (classification) {
      c.confidence.push_back(confidence(i));
      c.matched.push_back(in.matched(i));
      c.center_dist.push_back(in.center_dist(i));
    }
    const bool matched = in.matched(i) != 0;
    c.n_true_positives += matched;
    if (boxes) {
      tp_rows[num_tps] = i;
      tp_class[num_tps] = label;
      num_tps += matched;
    }
  }
  tp_rows.resize(num_tps);
  tp_class.resize(num_tps);
  if (boxes) GatherTruePositives(in, var_override, tp_rows, tp_class, &classes);
  return classes;
}

void EvaluateClassification(const ClassColumns& columns, const EvaluationOptions& options,
                            ClassResult* out) {
  ClassificationMetrics m = ComputeClassificationMetrics(columns.confidence, columns.matched,
                                                         columns.center_dist, options.classification);
  out->metrics[int(Metric::kDece)] = 100.0 * m.dece;
  out->metrics[int(Metric::kLaece)] = 100.0 * m.laece;
  out->metrics[int(Metric::kLaace)] = 100.0 * m.laace;
  out->metrics[int(Metric::kNll)] = m.nll;
  out->metrics[int(Metric::kBrier)] = m.brier;
  if (options.keep_curves) out->reliability = std::move(m.reliability);
}

void EvaluateRegression(const ClassColumns& columns, const EvaluationOptions& options,
                        ClassResult* out) {
  const auto n = static_cast<size_t>(columns.n_true_positives);
  std::vector<double> r(n), m2(n, 0.0);
  std::array<double, kBoxDims> mca{};
  for (int k = 0; k < kBoxDims; ++k) {
    const auto column = static_cast<size_t>(k);
    const Eigen::ArrayXd& residual = columns.residual[column];
    const Eigen::ArrayXd& var = columns.var[column];
    // StandardisedResidual(gt, mu, v) of calib/metrics.hpp from d = gt - mu
    // (d - 0 is d, bit for bit); off yaw its (gt - mu) / sqrt(v) on whole
    // columns, the same correctly rounded operations in SIMD, so the same
    // bits.
    if (k == kYawColumn) {
      for (size_t j = 0; j < n; ++j) {
        const auto e = static_cast<Eigen::Index>(j);
        r[j] = StandardisedResidual(residual(e), 0.0, var(e), true);
      }
    } else {
      Eigen::Map<Eigen::ArrayXd>(r.data(), static_cast<Eigen::Index>(n)) = residual / var.sqrt();
    }
    if (k < 3)
      for (size_t j = 0; j < n; ++j) m2[j] += r[j] * r[j];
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
  const bool has_boxes = (in.mean || in.f32.mean) && (overrides.var || in.var || in.f32.var) &&
                         (in.gt || in.f32.gt);
  const bool boxes = options.regression_metrics && has_boxes;
  const std::vector<ClassColumns> columns = SelectedColumns(
      in, threshold, confidence, options.classification_metrics, boxes, overrides.var);
  for (int c = 0; c < in.num_classes; ++c) {
    ClassResult& cr = result.classes[static_cast<size_t>(c)];
    const ClassColumns& class_columns = columns[static_cast<size_t>(c)];
    cr.n_detections = class_columns.n_detections;
    cr.n_true_positives = class_columns.n_true_positives;
    result.n_detections += cr.n_detections;
    result.n_true_positives += cr.n_true_positives;
    if (options.classification_metrics && cr.n_detections > 0)
      EvaluateClassification(class_columns, options, &cr);
    if (boxes && cr.n_true_positives > 0) EvaluateRegression(class_columns, options, &cr);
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
