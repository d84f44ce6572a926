#include "calib/fitters/fit_cost.hpp"

#include <algorithm>
#include <cmath>

#include "calib/grid.hpp"
#include "calib/math.hpp"

namespace calib {
namespace {

// Calibration (docs/choices.md, "Scheduling"): the constants below are
// means over the fit records (rows n, evaluations, generations, seconds) of
// the artefacts of one main-job sweep (scripts/demo.sh's sweep, --fitter
// ceres, --jobs 2) on the default data at commit 8b7bc6b, plus one
// `calib fit --fitter de` and one `--fitter nlopt` of DA-PS for the routes
// the main job does not run; benchmarks/fit_cost.py prints them again from
// any sweep folder. They are seconds on that machine, one thread; only
// their ratios matter (the order of work and the share of the ETA).

// Seconds per row and objective evaluation, by objective family.
constexpr double kClsValue = 9.0e-9;       // NLL or Brier, value only
constexpr double kClsGradient = 2.4e-8;    // value and gradient (Ceres, L-BFGS polish)
constexpr double kIsotonicValue = 5.0e-9;  // DA-IR: per row and log2(rows) (a sort and PAVA)
constexpr double kRegMcaValue = 2.0e-8;    // MCA of one output
constexpr double kRegNllValue = 6.0e-9;    // Gaussian NLL of one output, value only
constexpr double kRegNllGradient = 1.6e-8;
// The density-aware maps evaluate phi (a tanh) per row and parameter group.
constexpr double kDensityAwareFactor = 1.8;

// Mean evaluations of a fit by route.
constexpr double kCeresEvaluations = 60;      // L-BFGS line-search evaluations
constexpr double kDeGenerationsSmooth = 25;   // generations to DE's tol
constexpr double kDeGenerationsIsotonic = 40;  // DA-IR's piecewise-constant objective
constexpr double kDeGenerationsMca = 30;
constexpr double kNloptEvaluationsSmooth = 3000;

double PerRow(const maps::MethodTraits& t, double base) {
  return t.density_aware ? base * kDensityAwareFactor : base;
}

// DE's population (scipy's rule) times its generations plus the first one.
double DeEvaluations(const DeOptions& de, int dimension, double generations) {
  const double members = std::max(5, de.popsize * dimension);
  return members * (std::min(generations, static_cast<double>(de.maxiter)) + 1);
}

// The grid's (threshold, class) fits and their rows, as the fits select
// them: rows with sigmoid(logit) >= t (regression: true positives only);
// class-wise, each class with at least min_samples rows besides the global.
template <typename F>
void ForEachFit(const Detections& d, const std::vector<Eigen::Index>& rows, std::vector<double> grid,
                Scope scope, int min_samples, bool true_positives, F&& fit) {
  if (grid.empty()) grid = DefaultThresholds();
  const auto classes = static_cast<size_t>(std::max(d.num_classes(), 1));
  std::vector<std::vector<std::int64_t>> count(grid.size(), std::vector<std::int64_t>(classes, 0));
  for (Eigen::Index i : rows) {
    if (true_positives && !d.matched(i)) continue;
    const double s = math::Sigmoid(d.logit(i));
    for (size_t k = 0; k < grid.size(); ++k)
      if (s >= grid[k]) ++count[k][static_cast<size_t>(d.label(i))];
  }
  for (const auto& per_class : count) {
    std::int64_t all = 0;
    for (std::int64_t n : per_class) all += n;
    if (all == 0) continue;
    fit(all);
    if (scope != Scope::kClasswise) continue;
    for (std::int64_t n : per_class)
      if (n >= min_samples) fit(n);
  }
}

}  // namespace

double ExpectedFitSeconds(const ClassificationFitOptions& o, std::int64_t rows) {
  const maps::MethodTraits& t = maps::TraitsOf(o.method);
  const auto n = static_cast<double>(std::max<std::int64_t>(rows, 1));
  const double log_n = std::log2(n + 1);
  if (t.num_params == 0) return n * log_n * kIsotonicValue;  // one sort (IR) or binning (HB)
  if (t.kind == maps::FitKind::kIsotonic) {
    const double evaluations = o.fitter == Fitter::kNlopt
                                   ? o.nlopt.max_evaluations
                                   : DeEvaluations(o.de, t.num_params, kDeGenerationsIsotonic);
    return n * log_n * kIsotonicValue * evaluations;
  }
  const double gradient = PerRow(t, kClsGradient), value = PerRow(t, kClsValue);
  switch (o.fitter) {
    case Fitter::kCeres: return n * kCeresEvaluations * gradient;
    case Fitter::kDe:
      return n * (DeEvaluations(o.de, t.num_params, kDeGenerationsSmooth) * value +
                  (o.de.polish ? 2 * kCeresEvaluations * gradient : 0.0));
    case Fitter::kNlopt:
      return n * (std::min<double>(o.nlopt.max_evaluations, kNloptEvaluationsSmooth) * value +
                  (o.nlopt.polish ? 2 * kCeresEvaluations * gradient : 0.0));
  }
  return 0.0;
}

double ExpectedFitSeconds(const RegressionFitOptions& o, std::int64_t rows) {
  const maps::MethodTraits& t = maps::TraitsOf(o.method);
  const auto n = static_cast<double>(std::max<std::int64_t>(rows, 1));
  const bool mca = o.loss == VarianceLoss::kMca;
  const double value = PerRow(t, mca ? kRegMcaValue : kRegNllValue);
  const double gradient = PerRow(t, kRegNllGradient);
  const double polish = mca ? 0.0 : 2 * kCeresEvaluations * gradient;
  switch (o.fitter) {
    case Fitter::kCeres: return n * kCeresEvaluations * gradient;
    case Fitter::kDe:
      return n * (DeEvaluations(o.de, t.num_params, mca ? kDeGenerationsMca : kDeGenerationsSmooth) * value +
                  (o.de.polish ? polish : 0.0));
    case Fitter::kNlopt:
      return n * (std::min<double>(o.nlopt.max_evaluations, kNloptEvaluationsSmooth) * value +
                  (o.nlopt.polish ? polish : 0.0));
  }
  return 0.0;
}

double ExpectedArtefactSeconds(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const ClassificationFitOptions& o) {
  double total = 0.0;
  ForEachFit(d, rows, o.thresholds, o.scope, o.min_class_samples, false,
             [&](std::int64_t n) { total += ExpectedFitSeconds(o, n); });
  return total;
}

double ExpectedArtefactSeconds(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const RegressionFitOptions& o) {
  double total = 0.0;
  ForEachFit(d, rows, o.thresholds, o.scope, o.min_class_samples, true,
             [&](std::int64_t n) { total += kBoxDims * ExpectedFitSeconds(o, n); });
  return total;
}

}  // namespace calib
