// What every fitter returns, and the box bounds they search within.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace calib {

struct Bounds {
  std::vector<double> lower, upper;
  int dimension() const { return static_cast<int>(lower.size()); }
  // Equal lengths, finite, lower < upper.
  bool IsValid(std::string* error) const;
};

struct FitResult {
  std::string fitter;  // "de", "nlopt:GN_CRS2_LM", "ceres"
  std::vector<double> x;
  double value = 0.0;
  std::int64_t evaluations = 0;
  std::int64_t generations = 0;  // DE generations, or local iterations
  // DE: the trials that replaced their target member (ties included), of
  // the evaluations after the initial population; 0 for the other fitters.
  // It bounds what screening trials could save: an accepted trial's energy
  // joins the population, so it needs the full evaluation.
  std::int64_t accepted_trials = 0;
  bool converged = false;
  std::string message;
  double seconds = 0.0;

  // One line: fitter, value, evaluations, generations, convergence, time.
  std::string BriefReport() const;
};

}  // namespace calib
