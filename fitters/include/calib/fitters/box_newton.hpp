// A local Newton solver for small, smooth, box-bounded problems (the auto
// route's local search, docs/fitting.md): the objective's exact Hessian,
// damped (Levenberg-Marquardt) until it is positive definite and its steps
// reduce the objective as its model predicts, in the box scaled to the unit
// cube, the parameters at a bound that the gradient pushes outward held
// there.
#pragma once

#include <string>
#include <vector>

#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/objective.hpp"

namespace calib {

struct NewtonOptions {
  // Each iteration evaluates the value, gradient and Hessian once per trial
  // step; Newton from a start in the right basin needs 4 to 10.
  int max_iterations = 200;
  // Converged when every free parameter's gradient, scaled by its bound
  // width, is at most gradient_tolerance (1 + |f|): the objective is then
  // within about 1e-20 of the local minimum for the calibrators' curvatures.
  double gradient_tolerance = 1e-10;

  bool IsValid(std::string* error) const;
};

// Minimises `objective` (which must have a Hessian) from `start` (clamped
// into `bounds`). Parameters j with fixed[j] (when fixed is not empty) stay
// at their start. FitResult: fitter "newton", evaluations (one per value,
// gradient and Hessian), generations (iterations), converged (the gradient
// test passed), message.
FitResult BoxNewton(const Objective& objective, const Bounds& bounds, const std::vector<double>& start,
                    const NewtonOptions& options, const std::vector<bool>& fixed = {});

}  // namespace calib
