#include "calib/density/model.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>

#include "calib/error.hpp"
#include "calib/density/gaussian_density.hpp"
#include "calib/density/log_sum_exp.hpp"

namespace calib::density {
namespace {

constexpr Eigen::Index kScoreBlockRows = 256;

bool MarginalNormalization(const DensityModel& m) { return m.settings.Choice("normalize") == "marginal"; }

std::string ClassLabel(const std::vector<std::string>& names, int c) {
  return "class " + std::to_string(c) + " ('" + names[static_cast<size_t>(c)] + "')";
}

// Runs f(c) for every c in [0, n) in parallel and rethrows the exception of
// the first c, in order, that threw: the error reported does not depend on
// the threads.
template <typename F>
void ForEachInParallel(int n, F f) {
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n));
  tbb::parallel_for(0, n, [&](int c) {
    try {
      f(c);
    } catch (...) {
      errors[static_cast<size_t>(c)] = std::current_exception();
    }
  });
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

// Class log-densities of rows [begin, begin + count) into out (count x C):
// each distinct density once (fallback classes share the pooled one).
void ScoreBlock(const DensityModel& model, const FeatureView& x, Eigen::Index begin,
                Eigen::Index count, double* out) {
  const int c_count = model.num_classes();
  RowMatrixXd rows(count, x.cols());
  x.CopyRows(begin, count, rows.data());
  Eigen::VectorXd values(count);
  for (int c = 0; c < c_count; ++c) {
    const ClassDensity* density = model.classes[static_cast<size_t>(c)].density.get();
    int earlier = -1;
    for (int e = 0; e < c && earlier < 0; ++e) {
      if (model.classes[static_cast<size_t>(e)].density.get() == density) earlier = e;
    }
    if (earlier >= 0) {
      for (Eigen::Index i = 0; i < count; ++i) out[i * c_count + c] = out[i * c_count + earlier];
      continue;
    }
    density->LogDensity(rows.data(), count, values.data());
    for (Eigen::Index i = 0; i < count; ++i) out[i * c_count + c] = values(i);
  }
}

Quantiles QuantilesOf(std::vector<double> values, double lo, double hi) {
  return {LinearQuantile(values, lo), LinearQuantile(values, hi)};
}

void CheckSpread(const Quantiles& q, const std::string& what) {
  if (!(q.hi > q.lo) || !std::isfinite(q.lo) || !std::isfinite(q.hi)) {
    throw Error(ErrorCode::kFitFailed,
                what + ": its training log-densities have no spread (Q_0.999 = Q_0.001); its "
                       "queries are all alike, so the density cannot be normalised");
  }
}

// The quantiles of every class (and the pooled ones), from the training
// rows' class log-densities.
void FitQuantiles(DensityModel& model, const RowMatrixXd& class_log,
                  const std::vector<std::vector<Eigen::Index>>& rows_of, const FeatureSource& source) {
  const bool marginal = MarginalNormalization(model);
  const Eigen::Index n = class_log.rows();
  auto value = [&](Eigen::Index i, int c) {
    return marginal ? MarginalOf(model, class_log.row(i).data()) : class_log(i, c);
  };
  bool any_fallback = false;
  for (int c = 0; c < model.num_classes(); ++c) {
    ClassModel& cm = model.classes[static_cast<size_t>(c)];
    any_fallback = any_fallback || cm.fallback;
    if (cm.fallback) continue;
    std::vector<double> values;
    for (Eigen::Index i : rows_of[static_cast<size_t>(c)]) values.push_back(value(i, c));
    cm.quantiles = QuantilesOf(std::move(values), model.quantile_lo, model.quantile_hi);
    CheckSpread(cm.quantiles, source.name + ": " + ClassLabel(model.class_names, c));
  }
  if (!any_fallback) return;
  // The pooled quantiles: every training row, under the marginal or the
  // pooled fit (which every fallback class uses as its own).
  int fallback_class = 0;
  while (!model.classes[static_cast<size_t>(fallback_class)].fallback) ++fallback_class;
  std::vector<double> values(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) values[static_cast<size_t>(i)] = value(i, fallback_class);
  model.pooled_quantiles = QuantilesOf(std::move(values), model.quantile_lo, model.quantile_hi);
  CheckSpread(model.pooled_quantiles, source.name + ": the pooled fit");
  for (ClassModel& cm : model.classes) {
    if (cm.fallback) cm.quantiles = model.pooled_quantiles;
  }
}

}  // namespace

bool DensityFitRequest::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (!estimator) return fail("no estimator given; use one of " + EstimatorNames());
  if (settings.specs() != DefaultSettings(*estimator).specs()) {
    return fail("the settings are not " + std::string(estimator->name) + "'s");
  }
  if (num_classes < 0) return fail("num_classes must be >= 0");
  if (!class_names.empty() && num_classes != 0 && num_classes != static_cast<int>(class_names.size())) {
    return fail("num_classes differs from the number of class_names");
  }
  return true;
}

double LinearQuantile(std::span<double> values, double q) {
  std::sort(values.begin(), values.end());
  const auto n = static_cast<double>(values.size());
  const double virtual_index = (n - 1) * q;
  if (virtual_index >= n - 1) return values.back();
  if (virtual_index < 0) return values.front();
  const double previous = std::floor(virtual_index);
  const double gamma = virtual_index - previous;
  const double a = values[static_cast<size_t>(previous)], b = values[static_cast<size_t>(previous) + 1];
  // numpy's _lerp: a + (b - a) t, or b - (b - a)(1 - t) for t >= 0.5.
  const double diff = b - a;
  return gamma >= 0.5 ? b - diff * (1 - gamma) : a + diff * gamma;
}

double MarginalOf(const DensityModel& model, const double* class_log_densities) {
  return LogSumExpOf(model.num_classes(), [&](long c) {
    return class_log_densities[c] + model.classes[static_cast<size_t>(c)].log_prior;
  });
}

double Normalize(const Quantiles& q, double log_density) {
  const double t = (log_density - q.lo) / (q.hi - q.lo);
  return std::clamp(t, 0.0, 1.0);
}

DensityModel FitDensityModel(const FeatureView& x, std::span<const int> labels,
                             const DensityFitRequest& request) {
  std::string why;
  if (!request.IsValid(&why)) ThrowUsage("density fit: " + why);
  const FeatureSource& source = request.source;
  if (static_cast<Eigen::Index>(labels.size()) != x.rows()) {
    ThrowInvalidData(source.name + ": has " + std::to_string(x.rows()) + " rows but " +
                     source.label_name + " has " + std::to_string(labels.size()) +
                     "; give one label per query");
  }
  if (x.rows() == 0) ThrowInvalidData(source.name + ": holds no query; give the training queries");
  if (x.cols() == 0) ThrowInvalidData(source.name + ": the queries have no feature (D = 0)");
  int c_count = request.num_classes;
  if (c_count == 0) c_count = static_cast<int>(request.class_names.size());
  if (c_count == 0) c_count = *std::max_element(labels.begin(), labels.end()) + 1;
  CheckLabels(labels, c_count, source);
  CheckFinite(x, source);

  DensityModel model;
  model.estimator = request.estimator;
  model.settings = request.settings;
  model.seed = request.seed;
  model.dims = x.cols();
  model.input.rows = x.rows();
  model.class_names = request.class_names;
  for (int c = static_cast<int>(model.class_names.size()); c < c_count; ++c) model.class_names.push_back(std::to_string(c));
  model.classes.resize(static_cast<size_t>(c_count));

  std::vector<std::vector<Eigen::Index>> rows_of(static_cast<size_t>(c_count));
  for (Eigen::Index i = 0; i < x.rows(); ++i) rows_of[static_cast<size_t>(labels[static_cast<size_t>(i)])].push_back(i);
  const Eigen::Index min_samples =
      std::max<Eigen::Index>(request.settings.Integer("min_class_samples"),
                             request.estimator->min_samples(request.settings, x.cols()));
  for (int c = 0; c < c_count; ++c) {
    ClassModel& cm = model.classes[static_cast<size_t>(c)];
    cm.samples = static_cast<Eigen::Index>(rows_of[static_cast<size_t>(c)].size());
    if (cm.samples == 0) {
      ThrowInvalidData(source.name + ": " + ClassLabel(model.class_names, c) + " has no training query in " +
                       source.label_name + "; every class needs at least one (or leave it out of the class names)");
    }
    cm.fallback = cm.samples < min_samples;
    cm.log_prior = std::log(static_cast<double>(cm.samples) / static_cast<double>(x.rows()));
  }

  std::vector<std::unique_ptr<ClassDensity>> fitted(static_cast<size_t>(c_count));
  ForEachInParallel(c_count, [&](int c) {
    if (model.classes[static_cast<size_t>(c)].fallback) return;
    Rng rng(request.seed, static_cast<std::uint64_t>(c) + 1);
    const ClassRows rows{x, rows_of[static_cast<size_t>(c)]};
    fitted[static_cast<size_t>(c)] = request.estimator->fit(
        rows, request.settings, rng, source.name + ": " + ClassLabel(model.class_names, c));
  });
  if (request.estimator->finish) {
    std::vector<ClassDensity*> own;
    for (auto& f : fitted) {
      if (f) own.push_back(f.get());
    }
    request.estimator->finish(own, request.settings);
  }
  const bool any_fallback = std::any_of(model.classes.begin(), model.classes.end(),
                                        [](const ClassModel& cm) { return cm.fallback; });
  if (any_fallback) {
    const Eigen::Index needed = request.estimator->min_samples(request.settings, x.cols());
    if (x.rows() < needed) {
      ThrowInvalidData(source.name + ": " + std::to_string(x.rows()) + " training queries in all, fewer than the " +
                       std::to_string(needed) + " " + std::string(request.estimator->name) +
                       " needs even for the fit on every class's queries; give more training queries");
    }
    std::vector<Eigen::Index> all(static_cast<size_t>(x.rows()));
    for (Eigen::Index i = 0; i < x.rows(); ++i) all[static_cast<size_t>(i)] = i;
    Rng rng(request.seed, 0);
    auto pooled = request.estimator->fit(ClassRows{x, all}, request.settings, rng,
                                         source.name + ": the pooled fit (for classes with fewer than " +
                                             std::to_string(min_samples) + " queries)");
    model.pooled_notes = pooled->Notes();
    model.pooled = std::move(pooled);
  }
  for (int c = 0; c < c_count; ++c) {
    ClassModel& cm = model.classes[static_cast<size_t>(c)];
    if (cm.fallback) {
      cm.density = model.pooled;
    } else {
      cm.notes = fitted[static_cast<size_t>(c)]->Notes();
      cm.density = std::move(fitted[static_cast<size_t>(c)]);
    }
  }
  FitQuantiles(model, ClassLogDensities(model, x), rows_of, source);
  return model;
}

RowMatrixXd ClassLogDensities(const DensityModel& model, const FeatureView& x) {
  RowMatrixXd out(x.rows(), model.num_classes());
  const Eigen::Index blocks = (x.rows() + kScoreBlockRows - 1) / kScoreBlockRows;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index begin = b * kScoreBlockRows;
    ScoreBlock(model, x, begin, std::min(kScoreBlockRows, x.rows() - begin), out.row(begin).data());
  });
  return out;
}

Eigen::VectorXd MarginalLogDensity(const DensityModel& model, const FeatureView& x) {
  const RowMatrixXd class_log = ClassLogDensities(model, x);
  Eigen::VectorXd out(x.rows());
  for (Eigen::Index i = 0; i < x.rows(); ++i) out(i) = MarginalOf(model, class_log.row(i).data());
  return out;
}

Eigen::VectorXd NormalizedDensity(const DensityModel& model, const FeatureView& x,
                                  std::span<const int> labels, const FeatureSource& source) {
  CheckScorable(model, x, source);
  if (static_cast<Eigen::Index>(labels.size()) != x.rows()) {
    ThrowInvalidData(source.name + ": has " + std::to_string(x.rows()) + " rows but " +
                     source.label_name + " has " + std::to_string(labels.size()));
  }
  CheckLabels(labels, model.num_classes(), source);
  const bool marginal = MarginalNormalization(model);
  Eigen::VectorXd out(x.rows());
  const int c_count = model.num_classes();
  const Eigen::Index blocks = (x.rows() + kScoreBlockRows - 1) / kScoreBlockRows;
  tbb::parallel_for(Eigen::Index{0}, blocks, [&](Eigen::Index b) {
    const Eigen::Index begin = b * kScoreBlockRows, count = std::min(kScoreBlockRows, x.rows() - begin);
    RowMatrixXd class_log(count, c_count);
    ScoreBlock(model, x, begin, count, class_log.data());
    for (Eigen::Index i = 0; i < count; ++i) {
      const int c = labels[static_cast<size_t>(begin + i)];
      const double v = marginal ? MarginalOf(model, class_log.row(i).data()) : class_log(i, c);
      out(begin + i) = Normalize(model.classes[static_cast<size_t>(c)].quantiles, v);
    }
  });
  return out;
}

void CheckScorable(const DensityModel& model, const FeatureView& x, const FeatureSource& source) {
  if (x.cols() != model.dims) {
    ThrowInvalidData(source.name + ": the queries have " + std::to_string(x.cols()) +
                     " features but the density model was fitted on " + std::to_string(model.dims) +
                     "; score queries of the detector whose training queries the model was fitted on");
  }
  CheckFinite(x, source);
}

}  // namespace calib::density
