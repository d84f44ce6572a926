#include "calib/fitters/fit_cost.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "calib/grid.hpp"
#include "calib/math.hpp"

namespace calib {
namespace {

// Calibration (docs/choices.md, "Scheduling"): the constants below come
// from the fit records (rows n, evaluations, generations, seconds) of the
// artefacts of one main-job sweep (scripts/demo.sh's five-gamma sweep:
// --fitter ceres, --jobs 2, default data) at commit 7433b18 (the SIMD
// objective passes, DA-IR's angle search, the class-wise jobs reusing the
// global fits), on the 2-core machine alone: `benchmarks/fit_cost.py DIR`
// prints these figures from any sweep folder. The seconds are those of a
// fit sharing the cores with another job, and only the ratios matter (the
// order of work, the sweep's time estimate), never a result. The routes
// that sweep does not run (DE and NLopt on the smooth objectives, the
// Gaussian NLL of the variances) are scaled from the benchmarks' value
// against value-and-gradient throughput (docs/benchmarks.md).

// Seconds per row and objective evaluation of a density-free map.
constexpr double kClsGradient = 4.5e-9;    // value and gradient by Ceres (TS 4.6e-9, PS 4.1e-9)
constexpr double kClsValue = 4.0e-9;       // value alone (DE, NLopt): about 0.9 x the above
constexpr double kBetaFactor = 4.0;        // Beta's map (two logs a row): 1.9e-8
constexpr double kIsotonicValue = 2.4e-9;  // DA-IR: per row and log2(rows) (a sort and PAVA)
constexpr double kClosedFormValue = 9e-9;  // IR, HB: per row and log2(rows), once (IR 8.0e-9, HB 1.1e-8)
constexpr double kRegMcaValue = 4.2e-9;    // MCA of one output (TS 4.6e-9, Depth 3.8e-9)
// Not run by the measured sweep (the Gaussian NLL of one output): assumed
// as the classification NLL.
constexpr double kRegNllValue = kClsValue;
constexpr double kRegNllGradient = kClsGradient;
// The density-aware maps evaluate phi (a tanh) per row: Ceres DA-TS 1.2e-8,
// DA-PS 1.6e-8 against TS 4.6e-9; MCA DA-TS 4.6e-9 against Depth 3.8e-9.
constexpr double kClsDensityAwareFactor = 3.0;
constexpr double kRegDensityAwareFactor = 1.1;

// Mean evaluations of a fit by route, per parameter where they grow with
// the dimension: Ceres 10 (TS 10, PS 12.5, DA-TS 19, DA-PS 37, Beta 29
// evaluations); DE generations to scipy's tol 3.5 (DA-PS 14); DA-IR 5.1 in
// its one-dimensional angle search (2.4 per parameter in the full one:
// its piecewise-constant objective); MCA 12 (TS 12.3, Depth 29, DA-TS 34);
// NLopt's CRS2 on DA-PS 2800 evaluations.
constexpr double kCeresEvaluationsPerParameter = 10;
constexpr double kDeGenerationsSmooth = 3.5;
constexpr double kDeGenerationsAngle = 5.1;
constexpr double kDeGenerationsIsotonic = 2.4;
constexpr double kDeGenerationsMca = 12;
constexpr double kNloptEvaluationsSmooth = 2800;
// auto's local Newton solves: evaluations (value, gradient and Hessian) per
// fit by the map's number of density gains (the default data's 12-threshold
// fits, global and class-wise: TS, PS, Beta 10-14; DA-TS 24; DA-PS 73),
// and their cost against a value-and-gradient evaluation (BM_Objective_*:
// 1.05-1.4). Its exact scale search on the MCA costs about 90 evaluations.
constexpr double kAutoEvaluationsByGains[] = {12, 24, 73};
constexpr double kAutoHessianFactor = 1.2;
constexpr double kAutoScaleSearchEvaluations = 90;

double AutoEvaluations(const maps::MethodTraits& t) {
  int gains = 0;
  for (int j = 0; j < t.num_params; ++j) gains += t.params[static_cast<size_t>(j)].density_gain ? 1 : 0;
  return kAutoEvaluationsByGains[std::min(gains, 2)];
}

double PerRow(const maps::MethodTraits& t, double base) {
  if (t.task == Task::kRegression) return t.density_aware ? base * kRegDensityAwareFactor : base;
  if (t.name == std::string_view("Beta")) return base * kBetaFactor;
  return t.density_aware ? base * kClsDensityAwareFactor : base;
}

// DE's population (scipy's rule) times its generations plus the first one.
double DeEvaluations(const DeOptions& de, int dimension, double generations_per_parameter) {
  const double members = std::max(5, de.popsize * dimension);
  const double generations = std::min(generations_per_parameter * dimension, static_cast<double>(de.maxiter));
  return members * (generations + 1);
}

double CeresEvaluations(int dimension) { return kCeresEvaluationsPerParameter * dimension; }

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
  if (t.num_params == 0) return n * log_n * kClosedFormValue;  // one sort (IR) or binning (HB)
  if (t.kind == maps::FitKind::kIsotonic) {
    const bool angle = HasAngleSearch(o.method) && o.feature_search == FeatureSearch::kAngle;
    const double evaluations =
        o.fitter == Fitter::kNlopt ? o.nlopt.max_evaluations
        : angle                    ? DeEvaluations(o.de, 1, kDeGenerationsAngle)
                                   : DeEvaluations(o.de, t.num_params, kDeGenerationsIsotonic);
    return n * log_n * kIsotonicValue * evaluations;
  }
  const double gradient = PerRow(t, kClsGradient), value = PerRow(t, kClsValue);
  switch (o.fitter) {
    case Fitter::kAuto: return n * AutoEvaluations(t) * kAutoHessianFactor * gradient;
    case Fitter::kCeres: return n * CeresEvaluations(t.num_params) * gradient;
    case Fitter::kDe:
      return n * (DeEvaluations(o.de, t.num_params, kDeGenerationsSmooth) * value +
                  (o.de.polish ? 2 * CeresEvaluations(t.num_params) * gradient : 0.0));
    case Fitter::kNlopt:
      return n * (std::min<double>(o.nlopt.max_evaluations, kNloptEvaluationsSmooth) * value +
                  (o.nlopt.polish ? 2 * CeresEvaluations(t.num_params) * gradient : 0.0));
  }
  return 0.0;
}

double ExpectedFitSeconds(const RegressionFitOptions& o, std::int64_t rows) {
  const maps::MethodTraits& t = maps::TraitsOf(o.method);
  const auto n = static_cast<double>(std::max<std::int64_t>(rows, 1));
  const bool mca = o.loss == VarianceLoss::kMca;
  const double value = PerRow(t, mca ? kRegMcaValue : kRegNllValue);
  const double gradient = PerRow(t, kRegNllGradient);
  const double polish = mca ? 0.0 : 2 * CeresEvaluations(t.num_params) * gradient;
  switch (o.fitter) {
    case Fitter::kAuto:
      if (!mca) return n * AutoEvaluations(t) * kAutoHessianFactor * gradient;
      // TS: the scale search alone; Depth, DA-TS: DE first.
      return n * value * (kAutoScaleSearchEvaluations +
                          (t.num_params > 1 ? DeEvaluations(o.de, t.num_params, kDeGenerationsMca) : 0.0));
    case Fitter::kCeres: return n * CeresEvaluations(t.num_params) * gradient;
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
