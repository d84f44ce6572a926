#include "calib/fitters/box_newton.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "calib/definitions/maps.hpp"
#include "calib/error.hpp"

namespace calib {
namespace {

constexpr int kMax = maps::kMaxParameters;
using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;
using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;

// A point with its value, and its gradient and Hessian in the box scaled to
// the unit cube (y_j = (x_j - lower_j) / width_j), where one damping serves
// parameters of any unit.
struct Point {
  std::vector<double> x;
  double f = 0.0;
  Vector g;
  Matrix h;
};

class ScaledProblem {
 public:
  ScaledProblem(const Objective& objective, const Bounds& bounds)
      : objective_(objective), bounds_(bounds), k_(objective.dimension()) {}

  int dimension() const { return k_; }
  std::int64_t evaluations() const { return evaluations_; }
  double Width(int j) const { return bounds_.upper[j] - bounds_.lower[j]; }
  bool AtLower(const Point& p, int j) const { return p.x[j] <= bounds_.lower[j]; }
  bool AtUpper(const Point& p, int j) const { return p.x[j] >= bounds_.upper[j]; }

  Point Evaluate(std::vector<double> x) {
    Point p;
    double gradient[kMax], hessian[kMax * kMax];
    p.f = objective_.ValueGradientHessian(x.data(), gradient, hessian);
    ++evaluations_;
    p.g.resize(k_);
    p.h.resize(k_, k_);
    for (int i = 0; i < k_; ++i) {
      p.g(i) = gradient[i] * Width(i);
      for (int j = 0; j < k_; ++j) p.h(i, j) = hessian[i * k_ + j] * Width(i) * Width(j);
    }
    p.x = std::move(x);
    return p;
  }

  // x moved by the scaled step s, clamped into the box (a step that reaches
  // a bound lands on it exactly).
  std::vector<double> Moved(const Point& p, const Vector& s) const {
    std::vector<double> x = p.x;
    for (int j = 0; j < k_; ++j) {
      if (s(j) == 0.0) continue;
      x[j] = std::clamp(p.x[j] + s(j) * Width(j), bounds_.lower[j], bounds_.upper[j]);
    }
    return x;
  }

  // The scaled step x - p.x actually takes.
  Vector StepTo(const Point& p, const std::vector<double>& x) const {
    Vector s(k_);
    for (int j = 0; j < k_; ++j) s(j) = (x[j] - p.x[j]) / Width(j);
    return s;
  }

 private:
  const Objective& objective_;
  const Bounds& bounds_;
  int k_;
  std::int64_t evaluations_ = 0;
};

// The parameters free to move at p: not fixed, and not at a bound that the
// gradient pushes them past.
std::vector<int> FreeParameters(const ScaledProblem& problem, const Point& p, const std::vector<bool>& fixed) {
  std::vector<int> free;
  for (int j = 0; j < problem.dimension(); ++j) {
    if (!fixed.empty() && fixed[static_cast<size_t>(j)]) continue;
    if (problem.AtLower(p, j) && p.g(j) > 0.0) continue;
    if (problem.AtUpper(p, j) && p.g(j) < 0.0) continue;
    free.push_back(j);
  }
  return free;
}

// The damped Newton step on the free parameters, (H_FF + mu I) d = -g_F, or
// nothing when that matrix is not positive definite.
bool DampedStep(const Point& p, const std::vector<int>& free, double mu, Vector* step) {
  const int m = static_cast<int>(free.size());
  Matrix a(m, m);
  Vector b(m);
  for (int i = 0; i < m; ++i) {
    b(i) = -p.g(free[i]);
    for (int j = 0; j < m; ++j) a(i, j) = p.h(free[i], free[j]);
    a(i, i) += mu;
  }
  const Eigen::LLT<Matrix> llt(a);
  if (llt.info() != Eigen::Success) return false;
  const Vector d = llt.solve(b);
  if (!d.allFinite()) return false;
  step->setZero(p.g.size());
  for (int i = 0; i < m; ++i) (*step)(free[i]) = d(i);
  return true;
}

// The smallest damping that makes the free Hessian safely positive
// definite: 0 where it is (the Newton step), else its most negative
// eigenvalue's magnitude plus a millionth of its largest magnitude.
double DefiniteShift(const Point& p, const std::vector<int>& free) {
  const int m = static_cast<int>(free.size());
  Matrix a(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) a(i, j) = p.h(free[i], free[j]);
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(a, Eigen::EigenvaluesOnly);
  const double lowest = eigen.eigenvalues()(0), largest = eigen.eigenvalues().cwiseAbs().maxCoeff();
  const double margin = 1e-6 * std::max(largest, 1e-12);
  return lowest > margin ? 0.0 : margin - lowest;
}

// More trust-region damping after a poor or failed step: tenfold, from a
// millionth of the free Hessian's scale.
double MoreDamping(double tau, const Point& p, const std::vector<int>& free) {
  if (tau > 0.0) return 10.0 * tau;
  double scale = 0.0;
  for (int j : free) scale = std::max(scale, std::abs(p.h(j, j)));
  return 1e-6 * std::max(scale, 1e-6);
}

// The damping after a trial step of scaled length `failed` did not reduce
// the objective enough: the least of t, 4 t, 16 t, ..., from t =
// MoreDamping(tau) (ten times tau, or a millionth of the Hessian's scale),
// whose step, clamped into the box, is at most a quarter of `failed`. Raising the damping tenfold from a millionth of the
// Hessian's scale barely shortens the step for the first few tries, and each
// try costs an evaluation; the solves below cost none.
double DampingForShorterStep(const ScaledProblem& problem, const Point& p, const std::vector<int>& free,
                             double shift, double tau, double failed) {
  double t = MoreDamping(tau, p, free);
  for (int attempt = 0; attempt < 80; ++attempt, t *= 4.0) {
    Vector d;
    if (!DampedStep(p, free, shift + t, &d)) continue;
    if (problem.StepTo(p, problem.Moved(p, d)).norm() <= 0.25 * failed) return t;
  }
  return t;
}

// Whether the Newton model at p (its Hessian positive definite on the free
// parameters) promises a decrease below the rounding of f: half the Newton
// decrement g' H^-1 g at most a few units of f's last place. The gradient
// test cannot always pass there (a scaled gradient of 1e-10 is a decrease
// of 1e-22 on a curvature of 1), and no step can do better.
bool NothingLeftToGain(const Point& p, const std::vector<int>& free) {
  Vector d;
  if (!DampedStep(p, free, 0.0, &d)) return false;
  const double decrease = -0.5 * p.g.dot(d);
  return decrease >= 0.0 && decrease <= 4.0 * std::numeric_limits<double>::epsilon() * std::abs(p.f);
}

enum class Outcome { kConverged, kIterations, kNoDescent };

}  // namespace

bool NewtonOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) {
    *error = "newton max_iterations must be >= 1";
    return false;
  }
  if (!(gradient_tolerance > 0.0) || !std::isfinite(gradient_tolerance)) {
    *error = "newton gradient_tolerance must be a positive finite number";
    return false;
  }
  return true;
}

FitResult BoxNewton(const Objective& objective, const Bounds& bounds, const std::vector<double>& start,
                    const NewtonOptions& options, const std::vector<bool>& fixed) {
  std::string why;
  if (!options.IsValid(&why) || !bounds.IsValid(&why)) ThrowUsage("newton: " + why);
  if (!objective.HasHessian())
    throw Error(ErrorCode::kOther, "internal error: the " + objective.name() + " objective has no Hessian");
  const auto t0 = std::chrono::steady_clock::now();
  ScaledProblem problem(objective, bounds);
  std::vector<double> x0(start);
  for (int j = 0; j < problem.dimension(); ++j) x0[j] = std::clamp(x0[j], bounds.lower[j], bounds.upper[j]);
  Point at = problem.Evaluate(std::move(x0));
  if (!std::isfinite(at.f)) {
    throw Error(ErrorCode::kFitFailed, "the objective is not finite at the start point");
  }
  // The damping of a step is the shift that makes the free Hessian
  // positive definite (none in a convex region: the Newton step) plus tau,
  // a trust-region term grown when a step does worse than its model
  // predicts and cut tenfold when it does as well.
  double tau = 0.0;
  int iteration = 0;
  Outcome outcome = Outcome::kIterations;
  for (; iteration < options.max_iterations; ++iteration) {
    const std::vector<int> free = FreeParameters(problem, at, fixed);
    double projected = 0.0;
    for (int j : free) projected = std::max(projected, std::abs(at.g(j)));
    if (free.empty() || projected <= options.gradient_tolerance * (1.0 + std::abs(at.f)) ||
        NothingLeftToGain(at, free)) {
      outcome = Outcome::kConverged;
      break;
    }
    const double shift = DefiniteShift(at, free);
    bool moved = false;
    for (int attempt = 0; attempt < 60 && !moved; ++attempt) {
      Vector d;
      if (!DampedStep(at, free, shift + tau, &d)) {
        tau = MoreDamping(tau, at, free);
        continue;
      }
      const std::vector<double> x = problem.Moved(at, d);
      const Vector step = problem.StepTo(at, x);
      // Every free parameter's step points out of the box (the curvature
      // couples them): damp towards the gradient, which points inwards.
      if (step.isZero(0.0)) {
        tau = MoreDamping(tau, at, free);
        continue;
      }
      const double predicted = -(at.g.dot(step) + 0.5 * step.dot(at.h * step));
      if (!(predicted > 0.0)) {
        tau = MoreDamping(tau, at, free);
        continue;
      }
      Point trial = problem.Evaluate(x);
      const double actual = at.f - trial.f;
      const double ratio = actual / predicted;
      if (std::isfinite(trial.f) && actual > 0.0 && ratio >= 1e-4) {
        at = std::move(trial);
        if (ratio > 0.75) tau = 0.0;
        else if (ratio < 0.25) tau = MoreDamping(tau, at, free) / 2.5;
        moved = true;
      } else {
        tau = DampingForShorterStep(problem, at, free, shift, tau, step.norm());
      }
    }
    if (!moved) {
      outcome = Outcome::kNoDescent;
      break;
    }
  }
  FitResult r;
  r.fitter = "newton";
  r.x = at.x;
  r.value = at.f;
  r.evaluations = problem.evaluations();
  r.generations = iteration;
  r.converged = outcome == Outcome::kConverged;
  std::ostringstream msg;
  switch (outcome) {
    case Outcome::kConverged: msg << "converged (projected gradient, or no decrease left to gain)"; break;
    case Outcome::kIterations: msg << "stopped after " << options.max_iterations << " iterations"; break;
    case Outcome::kNoDescent: msg << "stopped: no damped step reduced the objective"; break;
  }
  r.message = msg.str();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace calib
