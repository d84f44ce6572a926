// The common surface of the per-class density estimators (DESIGN section
// 13): an estimator fits one class's training queries into a ClassDensity,
// which gives log q_c(z) for rows of features and lists its parameters as
// named arrays (what the model file stores, at full precision) and what its
// fit did. Each estimator is one EstimatorDefinition (name, settings, the
// least samples a class needs, fit, load); the registry lists them, and the
// model, the command line, Python and the model file take them from there
// (docs/adding-a-density-estimator.md).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/density/features.hpp"
#include "calib/density/settings.hpp"
#include "calib/rng.hpp"

namespace calib::density {

// One parameter array, row-major with its shape ([K, D, D] for covariances).
struct NamedArray {
  std::string name;
  std::vector<Eigen::Index> shape;
  Eigen::ArrayXd values;
};

struct ParameterSet {
  std::vector<NamedArray> arrays;
  // The array called `name`, checked to have `shape`; throws
  // Error(kInvalidData) naming `what` and the array otherwise.
  const NamedArray& Get(std::string_view name, const std::vector<Eigen::Index>& shape,
                        const std::string& what) const;
};

// A number a fit reports (iterations, convergence, the jitter added).
struct FitNote {
  std::string name;
  double value = 0;
};

// One class's training queries: rows `rows` of `features`, in file order.
struct ClassRows {
  FeatureView features;
  std::span<const Eigen::Index> rows;
  Eigen::Index size() const { return static_cast<Eigen::Index>(rows.size()); }
  RowMatrixXd Gather() const { return features.Gather(rows); }
};

class ClassDensity {
 public:
  virtual ~ClassDensity() = default;
  virtual Eigen::Index dims() const = 0;
  // log q_c of `count` rows (row-major doubles, count x dims()) into out.
  // The value of a row does not depend on the rows beside it.
  virtual void LogDensity(const double* rows, Eigen::Index count, double* out) const = 0;
  virtual ParameterSet Parameters() const = 0;
  virtual std::vector<FitNote> Notes() const { return {}; }
};

struct EstimatorDefinition {
  std::string_view name;
  std::string_view summary;
  // The estimator's own settings (the common ones are CommonSettingSpecs()).
  std::span<const SettingSpec> settings;
  // The fewest training queries a class needs for its own fit; a class with
  // fewer uses the fit on all classes' queries (DensityModel).
  Eigen::Index (*min_samples)(const Settings& settings, Eigen::Index dims);
  // Fits one class's queries (at least min_samples of them). Throws
  // Error(kFitFailed) when the fit cannot succeed; `what` names the class.
  std::unique_ptr<ClassDensity> (*fit)(const ClassRows& x, const Settings& settings, Rng& rng,
                                       const std::string& what);
  // Rebuilds a fitted class from its parameters; throws Error(kInvalidData)
  // naming `what` when they are inconsistent.
  std::unique_ptr<ClassDensity> (*load)(const ParameterSet& parameters, Eigen::Index dims,
                                        const Settings& settings, const std::string& what);
  // Optional (nullptr): a last step over every class's fit at once, in class
  // order (gda's joint jitter).
  void (*finish)(std::span<ClassDensity* const> fitted, const Settings& settings) = nullptr;
};

// gda, gmm, flow.
std::span<const EstimatorDefinition* const> Estimators();
// The estimator called `name`, or nullptr.
const EstimatorDefinition* FindEstimator(std::string_view name);
// "gda, gmm, flow", for messages.
std::string EstimatorNames();

// The settings every estimator has: min_class_samples, normalize.
std::span<const SettingSpec> CommonSettingSpecs();
// Defaults of the common settings and of `estimator`'s own.
Settings DefaultSettings(const EstimatorDefinition& estimator);

}  // namespace calib::density
