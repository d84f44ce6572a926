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
  bool converged = false;
  std::string message;
  double seconds = 0.0;

  // One line: fitter, value, evaluations, generations, convergence, time.
  std::string BriefReport() const;
};

}  // namespace calib
