// Local refinement of the smooth confidence objectives with Ceres
// (GradientProblem, L-BFGS, automatic differentiation). Ceres's gradient
// problems have no bounds, so each parameter is searched through
// x = lb + (ub - lb) sigmoid(u).
#pragma once

#include <iosfwd>
#include <vector>

#include "calib/calibrators.hpp"
#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/confidence_objectives.hpp"
#include "calib/objectives/variance_objectives.hpp"

namespace calib {

struct CeresOptions {
  // Ceres's default of 50 stops L-BFGS early on flat NLL valleys.
  int max_iterations = 500;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-14;
  int verbosity = 0;
  std::ostream* log = nullptr;

  bool IsValid(std::string* error) const;
};

// Minimises the mean loss of a parametric method (TS, PS, DA-TS, DA-PS) from
// `start` (clamped strictly inside the bounds).
FitResult CeresRefineConfidence(ClsMethod method, ConfidenceLoss loss,
                                const ConfidenceSlice& slice, double gamma, const Bounds& bounds,
                                const std::vector<double>& start, const CeresOptions& options);

// Minimises the mean Gaussian NLL of a variance calibrator on one output.
FitResult CeresRefineVariance(RegMethod method, const VarianceSlice& slice, double gamma,
                              const Bounds& bounds, const std::vector<double>& start,
                              const CeresOptions& options);

}  // namespace calib
