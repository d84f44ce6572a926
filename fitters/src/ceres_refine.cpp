#include "calib/fitters/ceres_refine.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ostream>

#include "calib/error.hpp"

namespace calib {
namespace {

// A cost (and, for Jets, its gradient) that Ceres may use; otherwise the
// evaluation is reported as failed and the line search backs off.
inline bool Finite(double v) { return std::isfinite(v); }
template <int N>
bool Finite(const ceres::Jet<double, N>& v) {
  return std::isfinite(v.a) && v.v.allFinite();
}

// x = lb + (ub - lb) sigmoid(u): the bounded parameters of unbounded u.
template <typename T>
void FromUnbounded(const T* u, const Bounds& bounds, int k, T* x) {
  for (int j = 0; j < k; ++j)
    x[j] = bounds.lower[j] + (bounds.upper[j] - bounds.lower[j]) * maps::Sigmoid(u[j]);
}

// The loss as a function of the unbounded parameters u.
template <class Map>
struct BoundedLoss {
  const ConfidenceSlice& slice;
  ConfidenceLoss loss;
  double gamma;
  const Bounds& bounds;

  template <typename T>
  bool operator()(const T* u, T* cost) const {
    T x[Map::kTraits.num_params];
    FromUnbounded(u, bounds, Map::kTraits.num_params, x);
    *cost = MeanConfidenceLoss<Map, T>(slice, loss, gamma, x);
    return Finite(*cost);
  }
};

template <class Map>
struct BoundedVarianceNll {
  const VarianceSlice& slice;
  double gamma;
  const Bounds& bounds;

  template <typename T>
  bool operator()(const T* u, T* cost) const {
    T x[Map::kTraits.num_params];
    FromUnbounded(u, bounds, Map::kTraits.num_params, x);
    *cost = MeanGaussianNll<Map, T>(slice, gamma, x);
    return Finite(*cost);
  }
};

// L-BFGS on `functor` (a bounded loss of k parameters) from `start`.
template <int k, class Functor>
FitResult Minimise(Functor* functor, const Bounds& bounds, const std::vector<double>& start,
                   const CeresOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  double u[k];
  for (int j = 0; j < k; ++j) {
    const double width = bounds.upper[j] - bounds.lower[j];
    // Strictly inside: a start on a bound would need u = +-inf.
    const double frac = std::clamp((start[j] - bounds.lower[j]) / width, 1e-9, 1.0 - 1e-9);
    u[j] = std::log(frac / (1.0 - frac));
  }
  ceres::GradientProblem problem(new ceres::AutoDiffFirstOrderFunction<Functor, k>(functor));
  ceres::GradientProblemSolver::Options solver;
  solver.line_search_direction_type = ceres::LBFGS;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = options.gradient_tolerance;
  solver.parameter_tolerance = options.parameter_tolerance;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(solver, problem, u, &summary);
  if (summary.termination_type == ceres::FAILURE) {
    throw Error(ErrorCode::kFitFailed, "Ceres refinement failed: " + summary.message);
  }
  FitResult r;
  r.fitter = "ceres";
  r.x.resize(k);
  FromUnbounded(u, bounds, k, r.x.data());
  r.value = summary.final_cost;
  r.evaluations = summary.num_cost_evaluations + summary.num_gradient_evaluations;
  r.generations = static_cast<std::int64_t>(summary.iterations.size());
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.message = summary.message;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (options.verbosity > 0 && options.log) *options.log << summary.BriefReport() << "\n";
  return r;
}

template <class Map>
FitResult Refine(ConfidenceLoss loss, const ConfidenceSlice& slice, double gamma,
                 const Bounds& bounds, const std::vector<double>& start,
                 const CeresOptions& options) {
  return Minimise<Map::kTraits.num_params>(new BoundedLoss<Map>{slice, loss, gamma, bounds}, bounds, start,
                                   options);
}

template <class Map>
FitResult RefineVariance(const VarianceSlice& slice, double gamma, const Bounds& bounds,
                         const std::vector<double>& start, const CeresOptions& options) {
  return Minimise<Map::kTraits.num_params>(new BoundedVarianceNll<Map>{slice, gamma, bounds}, bounds, start,
                                   options);
}

}  // namespace

FitResult CeresRefineVariance(RegMethod method, const VarianceSlice& slice, double gamma,
                              const Bounds& bounds, const std::vector<double>& start,
                              const CeresOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("ceres: " + why);
  if (!bounds.IsValid(&why)) ThrowUsage("ceres: " + why);
  return maps::VisitMap(method, [&](auto tag) {
    return RefineVariance<typename decltype(tag)::type>(slice, gamma, bounds, start, options);
  });
}

bool CeresOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) {
    *error = "max_iterations must be >= 1";
    return false;
  }
  return true;
}

FitResult CeresRefineConfidence(ClsMethod method, ConfidenceLoss loss,
                                const ConfidenceSlice& slice, double gamma, const Bounds& bounds,
                                const std::vector<double>& start, const CeresOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("ceres: " + why);
  if (!bounds.IsValid(&why)) ThrowUsage("ceres: " + why);
  return maps::VisitMap(method, [&](auto tag) -> FitResult {
    using Map = typename decltype(tag)::type;
    if constexpr (Map::kTraits.kind == maps::FitKind::kSmooth) {
      return Refine<Map>(loss, slice, gamma, bounds, start, options);
    } else {
      ThrowUsage(std::string("ceres refines only the smooth methods; ") + Map::kTraits.name +
                 " is fitted by de or nlopt, or in closed form");
    }
  });
}

}  // namespace calib
