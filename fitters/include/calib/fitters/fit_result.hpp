// What every fitter returns, and the box bounds they search within.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/definitions/artefact_model.hpp"

namespace calib {

struct Bounds {
  std::vector<double> lower, upper;
  int dimension() const { return static_cast<int>(lower.size()); }
  // Equal lengths, finite, lower < upper.
  bool IsValid(std::string* error) const;
};

struct FitResult {
  std::string fitter;  // "auto", "de", "nlopt:GN_CRS2_LM", "ceres"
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
  // auto: each local search it ran, in order (the kept one marked), and the
  // distinct local minima they found, lowest first (at most four): the warm
  // starts of the next threshold's fit.
  std::vector<StartRecord> starts;
  std::vector<std::vector<double>> minima;
  // auto, a map with density gains: where the naive start's first solve
  // (the gains held at 0) ended, the naive method's optimum; the next
  // threshold's naive start begins there.
  std::vector<double> naive;

  // One line: fitter, value, evaluations, generations, convergence, time.
  std::string BriefReport() const;
};

}  // namespace calib
