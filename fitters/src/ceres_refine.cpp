#include "calib/fitters/ceres_refine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ostream>

#include "calib/error.hpp"
#include "ceres_module.hpp"

namespace calib {
namespace {

// The objective as a function of unbounded u, x = lb + (ub - lb) sigmoid(u),
// with its analytic gradient by the chain rule (dx/du = (ub - lb) s (1 - s)).
// A non-finite cost or gradient reports the evaluation as failed, and the
// line search backs off.
class BoundedObjective {
 public:
  BoundedObjective(std::unique_ptr<Objective> objective, const Bounds& bounds)
      : objective_(std::move(objective)), bounds_(bounds) {}

  int NumParameters() const { return objective_->dimension(); }

  bool Evaluate(const double* u, double* cost, double* gradient) const {
    const int k = NumParameters();
    double x[kMaxParams], dx_du[kMaxParams], dcost_dx[kMaxParams];
    for (int j = 0; j < k; ++j) {
      const double s = maps::Sigmoid(u[j]);
      const double width = bounds_.upper[j] - bounds_.lower[j];
      x[j] = bounds_.lower[j] + width * s;
      dx_du[j] = width * s * (1.0 - s);
    }
    if (gradient == nullptr) {
      *cost = objective_->Value(x);
      return std::isfinite(*cost);
    }
    *cost = objective_->ValueAndGradient(x, dcost_dx);
    bool finite = std::isfinite(*cost);
    for (int j = 0; j < k; ++j) {
      gradient[j] = dcost_dx[j] * dx_du[j];
      finite = finite && std::isfinite(gradient[j]);
    }
    return finite;
  }

 private:
  static constexpr int kMaxParams = maps::kMaxParameters;
  std::unique_ptr<Objective> objective_;
  const Bounds& bounds_;
};

// L-BFGS on `objective` (k parameters within `bounds`) from `start`, by the
// Ceres module (ceres::GradientProblemSolver).
FitResult Minimise(std::unique_ptr<Objective> objective, const Bounds& bounds,
                   const std::vector<double>& start, const CeresOptions& options) {
  const ceres_module::SolveFunction solve = ceres_module::LoadSolve();
  const auto t0 = std::chrono::steady_clock::now();
  const int k = objective->dimension();
  std::vector<double> u(static_cast<size_t>(k));
  for (int j = 0; j < k; ++j) {
    const double width = bounds.upper[j] - bounds.lower[j];
    // Strictly inside: a start on a bound would need u = +-inf.
    const double frac = std::clamp((start[j] - bounds.lower[j]) / width, 1e-9, 1.0 - 1e-9);
    u[j] = std::log(frac / (1.0 - frac));
  }
  const BoundedObjective bounded(std::move(objective), bounds);
  ceres_module::Request request;
  request.dimension = k;
  request.evaluate = [&bounded](const double* at, double* cost, double* gradient) {
    return bounded.Evaluate(at, cost, gradient);
  };
  request.max_iterations = options.max_iterations;
  request.function_tolerance = options.function_tolerance;
  request.gradient_tolerance = options.gradient_tolerance;
  request.parameter_tolerance = options.parameter_tolerance;
  request.brief_report = options.verbosity > 0 && options.log;
  ceres_module::Report summary;
  solve(request, &u, &summary);
  if (summary.termination == ceres_module::Termination::kFailure) {
    throw Error(ErrorCode::kFitFailed, "Ceres refinement failed: " + summary.message);
  }
  FitResult r;
  r.fitter = "ceres";
  r.x.resize(k);
  for (int j = 0; j < k; ++j)
    r.x[static_cast<size_t>(j)] =
        bounds.lower[j] + (bounds.upper[j] - bounds.lower[j]) * maps::Sigmoid(u[static_cast<size_t>(j)]);
  r.value = summary.final_cost;
  r.evaluations = summary.cost_evaluations + summary.gradient_evaluations;
  r.generations = summary.iterations;
  r.converged = summary.termination == ceres_module::Termination::kConvergence;
  r.message = summary.message;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (request.brief_report) *options.log << summary.brief_report << "\n";
  return r;
}

}  // namespace

FitResult CeresRefineVariance(RegMethod method, const VarianceSlice& slice, double gamma,
                              const Bounds& bounds, const std::vector<double>& start,
                              const CeresOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("ceres: " + why);
  if (!bounds.IsValid(&why)) ThrowUsage("ceres: " + why);
  return Minimise(MakeVarianceObjective(method, VarianceLoss::kGaussianNll, slice, gamma), bounds,
                  start, options);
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
  const maps::MethodTraits& traits = maps::TraitsOf(method);
  if (traits.kind != maps::FitKind::kSmooth) {
    ThrowUsage(std::string("ceres refines only the smooth methods; ") + traits.name +
               " is fitted by de or nlopt, or in closed form");
  }
  return Minimise(MakeConfidenceObjective(method, loss, slice, gamma), bounds, start, options);
}

}  // namespace calib
