// The query-density model of DESIGN section 13: one estimator per class
// fitted on the class's training queries, the priors w_c = N_c / sum N_k, the
// marginal log q(z) = logsumexp_c(log q_c(z) + log w_c), and the per-class
// quantiles Q_0.001 and Q_0.999 of the training log-densities (numpy's
// linear interpolation) that normalise it:
// density = clip((log q(z) - Q_lo) / (Q_hi - Q_lo), 0, 1) with the predicted
// class's quantiles.
//
// A class with fewer training queries than its estimator needs
// (min_class_samples, and the estimator's own minimum) falls back, as the
// artefact's class-wise fits do: its q_c is the estimator fitted on every
// class's queries pooled, and its quantiles are those of the pooled queries;
// its prior stays N_c / N. The model records the fallback. A class with no
// training query at all is refused.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/density/estimator.hpp"

namespace calib::density {

struct Quantiles {
  double lo = 0, hi = 0;
};

struct ClassModel {
  Eigen::Index samples = 0;
  bool fallback = false;  // uses the pooled fit and the pooled quantiles
  double log_prior = 0;
  Quantiles quantiles;
  std::vector<FitNote> notes;
  std::shared_ptr<const ClassDensity> density;  // the pooled one when fallback
};

// What the model was fitted on (the command line fills it; arrays from
// Python leave the path and digest empty).
struct ModelInput {
  std::string path, sha256;
  Eigen::Index rows = 0;
};

struct DensityModel {
  const EstimatorDefinition* estimator = nullptr;
  Settings settings;
  std::uint64_t seed = 0;
  Eigen::Index dims = 0;
  std::vector<std::string> class_names;  // "0", "1", ... when the input named none
  double quantile_lo = 0.001, quantile_hi = 0.999;
  std::vector<ClassModel> classes;
  // The fit on every class's queries, when a class fell back.
  std::shared_ptr<const ClassDensity> pooled;
  Quantiles pooled_quantiles;
  std::vector<FitNote> pooled_notes;
  ModelInput input;

  int num_classes() const { return static_cast<int>(classes.size()); }
};

struct DensityFitRequest {
  const EstimatorDefinition* estimator = nullptr;
  Settings settings;  // DefaultSettings(*estimator), changed as asked
  std::uint64_t seed = 0;
  std::vector<std::string> class_names;  // empty: "0", "1", ..., one per class
  int num_classes = 0;                   // 0: max(label) + 1 (or class_names' size)
  FeatureSource source;                  // names the input in messages

  bool IsValid(std::string* why) const;
};

// Fits every class (in parallel over classes; each class's draws come from
// its own stream of the seed, so the result does not depend on the threads).
// Throws Error(kInvalidData) for non-finite features, labels out of range or
// an empty class, Error(kFitFailed) when a class's fit fails.
DensityModel FitDensityModel(const FeatureView& x, std::span<const int> labels,
                             const DensityFitRequest& request);

// log q_c(z) of every row for every class, [rows, C] row-major.
RowMatrixXd ClassLogDensities(const DensityModel& model, const FeatureView& x);

// The marginal log q(z) per row (and, when class_log_densities is not null,
// the class log-densities as ClassLogDensities).
Eigen::VectorXd MarginalLogDensity(const DensityModel& model, const FeatureView& x);

// Section 13's density in [0, 1] of each row, normalised with the quantiles
// of its label's class (labels checked against the model's classes).
Eigen::VectorXd NormalizedDensity(const DensityModel& model, const FeatureView& x,
                                  std::span<const int> labels, const FeatureSource& source = {});

// The pieces, for tests and for callers that have log-densities already:
// the marginal of one row's class log-densities and its normalisation.
double MarginalOf(const DensityModel& model, const double* class_log_densities);
double Normalize(const Quantiles& q, double log_density);

// numpy.quantile(values, q) with the default method "linear" (values sorted
// in place).
double LinearQuantile(std::span<double> values, double q);

// Checks a query matrix against a model before scoring it: the feature
// dimension and finiteness; throws Error(kInvalidData) naming `source`.
void CheckScorable(const DensityModel& model, const FeatureView& x, const FeatureSource& source);

}  // namespace calib::density
