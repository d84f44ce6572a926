#include "steps/evaluation_step.hpp"

#include <tbb/parallel_for.h>

#include "calib/error.hpp"

namespace calib::app {

bool HasFitsAt(const Artefact& artefact, const std::vector<double>& grid) {
  for (double t : grid)
    if (artefact.FitAt(t) == nullptr) return false;
  return true;
}

void RequireFitsAt(const Artefact& artefact, const std::string& artefact_path, const std::vector<double>& grid) {
  for (double t : grid) {
    if (artefact.FitAt(t) == nullptr) {
      ThrowUsage("--thresholds: " + artefact_path + " has no fit at threshold " + std::to_string(t) +
                 "; evaluate at thresholds of its grid");
    }
  }
}

Evaluation EvaluateOnGrid(const EvaluationInput& base, const EvaluationRows& in, const Artefact* artefact,
                          const std::string& artefact_path, const std::vector<double>& grid,
                          const EvaluationOptions& options) {
  if (artefact != nullptr) RequireFitsAt(*artefact, artefact_path, grid);
  std::vector<ThresholdResult> per_threshold(grid.size());
  tbb::parallel_for(size_t{0}, grid.size(), [&](size_t t) {
    // Only what the artefact changes is computed per threshold; the rest of
    // the input is shared, not copied.
    Eigen::ArrayXd confidence;
    BoxArray var;
    EvaluationOverrides overrides;
    if (artefact != nullptr) {
      const ThresholdFit& fit = *artefact->FitAt(grid[t]);  // checked above
      if (artefact->task() == Task::kClassification) {
        confidence = CalibratedConfidences(*artefact, fit, in.data, in.rows, in.path);
        overrides.confidence = &confidence;
      } else if (base.var || base.f32.var) {
        var = CalibratedVariances(*artefact, fit, in.data, in.rows, in.path);
        overrides.var = &var;
      }
    }
    per_threshold[t] = EvaluateThreshold(base, grid[t], options, overrides);
  });
  return Summarise(std::move(per_threshold), in.data.num_classes());
}

}  // namespace calib::app
