#include "calib/evaluate.hpp"

#include <tbb/parallel_for.h>

#include <cassert>
#include <span>
#include <string>
#include <type_traits>
#include <utility>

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

// Shared by the overloads: D is `const Detections&` (copies) or
// `Detections&` whose columns may be taken and are released once gathered,
// but for those `keep` names (copied, and left in `d`).
template <typename D>
EvaluationInput MakeInput(D& d, const std::vector<Eigen::Index>& rows,
                          const ArtefactInputs& keep = {}) {
  constexpr bool take = !std::is_const_v<D>;
  auto from = [](auto& column) -> decltype(auto) {
    if constexpr (take) return std::move(column);
    else return static_cast<const std::remove_reference_t<decltype(column)>&>(column);
  };
  EvaluationInput in;
  const auto n = static_cast<Eigen::Index>(rows.size());
  const bool every_row = IsEveryRow(rows, d.size());
  // Every map reads the label (a class-wise artefact's per-class fits); the
  // confidence maps the logit, and both the ego distance and the density.
  const bool keep_any = keep.confidence_maps || keep.variance_maps;
  in.num_classes = d.num_classes();
  in.selection_score.resize(n);
  for (Eigen::Index j = 0; j < n; ++j)
    in.selection_score(j) = math::Sigmoid(d.logit(rows[static_cast<size_t>(j)]));
  if (d.score_calibrated) {
    in.confidence = Gather(from(*d.score_calibrated), rows, every_row);
    in.confidence_source = "score_calibrated";
  }
  if (keep_any) in.label = Gather(std::as_const(d.label), rows, every_row);
  else in.label = Gather(from(d.label), rows, every_row);
  in.matched = Gather(from(d.matched), rows, every_row);
  in.center_dist = Gather(from(d.center_dist), rows, every_row);
  if constexpr (take) {
    if (!keep.confidence_maps) d.logit.resize(0);
    d.sample.resize(0);
    d.score_calibrated.reset();
  }
  const bool var_calibrated = d.var_calibrated.has_value();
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
      // Taken even for variance maps: they then read the input's var, which
      // is the detections' (EvaluateOnGrid).
      box(in.var, d.var);
      box(in.f32.var, d.f32.var);
    }
    box(in.gt, d.gt);
    box(in.f32.gt, d.f32.gt);
  } else {
    in.regression_absent_reason = DescribeMissingBoxes(d);
  }
  if constexpr (take) {
    // With var_calibrated the input's var is that one: variance maps keep
    // the detections' own.
    if (!keep.variance_maps || !var_calibrated) {
      d.var.reset();
      d.f32.var.reset();
    }
    d.f32.mean.reset();
    d.f32.gt.reset();
    d.var_calibrated.reset();
    if (!keep_any) {
      d.label.resize(0);
      d.ego_dist.reset();
      d.density.reset();
      d.z_dens.reset();
    }
    d.matched.resize(0);
    d.center_dist.resize(0);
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

EvaluationInput MakeEvaluationInput(Detections& d, const std::vector<Eigen::Index>& rows,
                                    const ArtefactInputs& keep) {
  return MakeInput(d, rows, keep);
}

namespace {

// What one threshold's metrics read, class by class, each class's rows in
// input order: its selected detections' confidence, outcome and centre
// distance, and the rows of its true positives. A class's rows are spread
// over the whole input, so each column is gathered for all classes in one
// pass (a gather per class read every column once per class: 27 % of an
// evaluation on the default data's test part).
struct ClassColumns {
  std::vector<double> confidence, center_dist;
  std::vector<std::uint8_t> matched;
  Eigen::Index n_detections = 0;
  Eigen::Index n_true_positives = 0;
};

struct SelectedRows {
  std::vector<ClassColumns> classes;
  // The true positives' rows in input order and their classes; listed only
  // when their boxes are read.
  std::vector<Eigen::Index> tp_rows;
  std::vector<int> tp_class;
};

// Calls f(array) with whichever storage holds a box array (float32 widens
// exactly when read as a double), so that it is settled once a column.
template <typename F>
void WithBoxes(const std::optional<BoxArray>& wide, const std::optional<BoxArrayF>& single,
               const F& f) {
  if (wide) f(*wide);
  else f(*single);
}

// value(j, rows[j]) for the j-th of `rows` into its class's column of
// `out`, in the order of `rows`.
template <typename Value>
void GatherByClass(const Value& value, const std::vector<Eigen::Index>& rows,
                   const std::vector<int>& row_class, std::vector<Eigen::ArrayXd>* out,
                   std::vector<Eigen::Index>* next) {
  std::fill(next->begin(), next->end(), Eigen::Index{0});
  for (size_t j = 0; j < rows.size(); ++j) {
    const auto c = static_cast<size_t>(row_class[j]);
    (*out)[c]((*next)[c]++) = value(j, rows[j]);
  }
}

// Each class's selected columns and the true positives' rows, allocated at
// their sizes: a first pass counts each class's selected rows and true
// positives, a second writes every row into its class's next slot and
// advances the slot only when the row is selected (and the true positives'
// list only when it is also matched), without a branch (a row's selection
// and match follow no pattern a branch predictor could learn: they were
// most of this function's time). Nothing is sized by the whole input: with
// the thresholds evaluated in parallel, lists of every row took more than
// the input's arrays on 2.5 M detections.
SelectedRows SelectedColumns(const EvaluationInput& in, double t, const Eigen::ArrayXd& confidence,
                             bool classification, bool boxes) {
  const auto num_classes = static_cast<size_t>(in.num_classes);
  const Eigen::Index n = in.selection_score.size();
  SelectedRows out;
  out.classes.resize(num_classes);
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool selected = in.selection_score(i) >= t;
    ClassColumns& c = out.classes[static_cast<size_t>(in.label(i))];
    c.n_detections += selected;
    c.n_true_positives += selected & (in.matched(i) != 0);
  }
  Eigen::Index num_tps = 0;
  for (ClassColumns& c : out.classes) {
    num_tps += c.n_true_positives;
    if (classification) {  // one slot more: the last unselected rows' writes
      c.confidence.resize(static_cast<size_t>(c.n_detections) + 1);
      c.center_dist.resize(static_cast<size_t>(c.n_detections) + 1);
      c.matched.resize(static_cast<size_t>(c.n_detections) + 1);
    }
  }
  if (boxes) {
    out.tp_rows.resize(static_cast<size_t>(num_tps) + 1);
    out.tp_class.resize(static_cast<size_t>(num_tps) + 1);
  }
  std::vector<size_t> next(num_classes, 0);
  size_t next_tp = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool selected = in.selection_score(i) >= t;
    const int label = in.label(i);
    const auto c = static_cast<size_t>(label);
    if (classification) {
      ClassColumns& columns = out.classes[c];
      columns.confidence[next[c]] = confidence(i);
      columns.matched[next[c]] = in.matched(i);
      columns.center_dist[next[c]] = in.center_dist(i);
      next[c] += selected;
    }
    if (boxes) {
      out.tp_rows[next_tp] = i;
      out.tp_class[next_tp] = label;
      next_tp += selected & (in.matched(i) != 0);
    }
  }
  for (ClassColumns& c : out.classes) {
    if (!classification) continue;
    c.confidence.pop_back();
    c.center_dist.pop_back();
    c.matched.pop_back();
  }
  if (boxes) {
    out.tp_rows.pop_back();
    out.tp_class.pop_back();
  }
  return out;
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

// The regression metrics of every class with true positives, one output at
// a time: its gt - mean and var are gathered for all classes in one pass
// each and dropped before the next output's, so that a threshold holds two
// columns of its true positives rather than fourteen (with the thresholds
// evaluated in parallel, fourteen took 1.4 x the arrays' size on 2.5 M
// detections).
void EvaluateRegression(const EvaluationInput& in, const EvaluationOverrides& overrides,
                        const SelectedRows& selected, const EvaluationOptions& options,
                        std::vector<ClassResult>* results) {
  const BoxArray* tp_var = overrides.true_positive_var;
  if (tp_var != nullptr && tp_var->rows() != static_cast<Eigen::Index>(selected.tp_rows.size())) {
    throw Error(ErrorCode::kOther, "EvaluateThreshold: true_positive_var has " +
                                       std::to_string(tp_var->rows()) + " rows for " +
                                       std::to_string(selected.tp_rows.size()) + " true positives");
  }
  const size_t num_classes = selected.classes.size();
  std::vector<Eigen::ArrayXd> residual(num_classes), var(num_classes), m2(num_classes);
  for (size_t c = 0; c < num_classes; ++c) {
    const Eigen::Index n = selected.classes[c].n_true_positives;
    residual[c].resize(n);
    var[c].resize(n);
    m2[c] = Eigen::ArrayXd::Zero(n);
  }
  std::vector<std::array<double, kBoxDims>> mca(num_classes);
  std::vector<double> r;
  std::vector<Eigen::Index> next(num_classes);
  const auto& rows = selected.tp_rows;
  const auto& row_class = selected.tp_class;
  for (int k = 0; k < kBoxDims; ++k) {
    WithBoxes(in.gt, in.f32.gt, [&](const auto& gt) {
      WithBoxes(in.mean, in.f32.mean, [&](const auto& mean) {
        // gt - mu in double, as StandardisedResidual computes it.
        GatherByClass(
            [&](size_t, Eigen::Index i) {
              return static_cast<double>(gt(i, k)) - static_cast<double>(mean(i, k));
            },
            rows, row_class, &residual, &next);
      });
    });
    const auto gather_var = [&](const auto& v) {
      GatherByClass([&](size_t, Eigen::Index i) { return static_cast<double>(v(i, k)); }, rows,
                    row_class, &var, &next);
    };
    if (tp_var != nullptr) {
      // Row j of the true positives' variances is the j-th true positive's.
      GatherByClass([&](size_t j, Eigen::Index) { return (*tp_var)(static_cast<Eigen::Index>(j), k); },
                    rows, row_class, &var, &next);
    } else if (overrides.var != nullptr) {
      gather_var(*overrides.var);
    } else {
      WithBoxes(in.var, in.f32.var, gather_var);
    }
    for (size_t c = 0; c < num_classes; ++c) {
      const auto n = static_cast<size_t>(selected.classes[c].n_true_positives);
      if (n == 0) continue;
      r.resize(n);
      // StandardisedResidual(gt, mu, v) of calib/metrics.hpp from d = gt -
      // mu (d - 0 is d, bit for bit); off yaw its (gt - mu) / sqrt(v) on
      // whole columns, the same correctly rounded operations in SIMD, so the
      // same bits.
      if (k == kYawColumn) {
        for (size_t j = 0; j < n; ++j) {
          const auto e = static_cast<Eigen::Index>(j);
          r[j] = StandardisedResidual(residual[c](e), 0.0, var[c](e), true);
        }
      } else {
        Eigen::Map<Eigen::ArrayXd>(r.data(), static_cast<Eigen::Index>(n)) = residual[c] / var[c].sqrt();
      }
      if (k < 3)
        for (size_t j = 0; j < n; ++j) m2[c](static_cast<Eigen::Index>(j)) += r[j] * r[j];
      CoverageCurve curve = ComputeCoverage(r, options.mca_variant);
      mca[c][static_cast<size_t>(k)] = 100.0 * MiscalibrationArea(curve, options.mca_variant);
      if (options.keep_curves) (*results)[c].coverage.push_back(std::move(curve));
    }
  }
  for (size_t c = 0; c < num_classes; ++c) {
    if (selected.classes[c].n_true_positives == 0) continue;
    ClassResult* out = &(*results)[c];
    const auto& m = mca[c];
    out->metrics[int(Metric::kMcaXyz)] = (m[0] + m[1] + m[2]) / 3.0;
    out->metrics[int(Metric::kMcaLwh)] = (m[3] + m[4] + m[5]) / 3.0;
    out->metrics[int(Metric::kMcaYaw)] = m[6];
    out->metrics[int(Metric::kKsXyz)] =
        100.0 * KsChiSquare(std::span<const double>(m2[c].data(), static_cast<size_t>(m2[c].size())), 3.0);
  }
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
  const bool has_boxes = (in.mean || in.f32.mean) &&
                         (overrides.true_positive_var || overrides.var || in.var || in.f32.var) &&
                         (in.gt || in.f32.gt);
  const bool boxes = options.regression_metrics && has_boxes;
  SelectedRows selected =
      SelectedColumns(in, threshold, confidence, options.classification_metrics, boxes);
  for (int c = 0; c < in.num_classes; ++c) {
    ClassResult& cr = result.classes[static_cast<size_t>(c)];
    ClassColumns& class_columns = selected.classes[static_cast<size_t>(c)];
    cr.n_detections = class_columns.n_detections;
    cr.n_true_positives = class_columns.n_true_positives;
    result.n_detections += cr.n_detections;
    result.n_true_positives += cr.n_true_positives;
    if (options.classification_metrics && cr.n_detections > 0)
      EvaluateClassification(class_columns, options, &cr);
    // Freed before the regression metrics gather their columns.
    std::vector<double>().swap(class_columns.confidence);
    std::vector<double>().swap(class_columns.center_dist);
    std::vector<std::uint8_t>().swap(class_columns.matched);
  }
  if (boxes) EvaluateRegression(in, overrides, selected, options, &result.classes);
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
