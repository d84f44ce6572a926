// Global search with NLopt on a bounded objective, optionally followed by a
// gradient-based local refinement. NLopt's failures become calib::Error with
// ErrorCode::kFitFailed; an exception thrown by the objective keeps its message.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string_view>
#include <vector>

#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/objective.hpp"

namespace calib {

enum class NloptAlgorithm {
  kCrs2Lm,    // GN_CRS2_LM: controlled random search with local mutation
  kIsres,     // GN_ISRES: improved stochastic ranking evolution strategy
  kDirectL,   // GN_DIRECT_L: locally biased DIRECT (deterministic)
  kMlslLds,   // G_MLSL_LDS: multi-level single linkage with a local optimiser
};
std::string_view NloptAlgorithmName(NloptAlgorithm a);  // "GN_CRS2_LM", ...

struct NloptOptions {
  NloptAlgorithm algorithm = NloptAlgorithm::kCrs2Lm;
  // Evaluation budget of the global phase: the main cost control.
  int max_evaluations = 20000;
  // Relative tolerances; tight values make the global phase use its budget.
  double ftol_rel = 1e-12;
  double xtol_rel = 1e-10;
  // 0: NLopt's default population (CRS2 and ISRES).
  int population = 0;
  // After the global phase, refine with LD_LBFGS from its best point and from
  // the start point when the objective has a gradient, keeping the best
  // (MLSL's own local optimiser is LD_LBFGS, or LN_BOBYQA without gradient).
  bool polish = true;
  std::uint64_t seed = 0;
  int verbosity = 0;
  std::ostream* log = nullptr;

  bool IsValid(std::string* error) const;
};

// `start` is the initial point (clamped into the bounds).
FitResult NloptSearch(const Objective& objective, const Bounds& bounds,
                      const std::vector<double>& start, const NloptOptions& options);

}  // namespace calib
