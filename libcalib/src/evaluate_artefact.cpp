#include "calib/evaluate_artefact.hpp"

#include <tbb/parallel_for.h>

#include <limits>

#include "calib/error.hpp"

namespace calib {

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

namespace {

// Positions in the evaluated rows that threshold t selects (and, for
// `matched_only`, that are true positives), and their rows of the file,
// compacted without a branch (the selection follows no pattern a branch
// predictor could learn).
void UsedRows(const EvaluationInput& base, const EvaluationRows& in, double t, bool matched_only,
              std::vector<Eigen::Index>* positions, std::vector<Eigen::Index>* file_rows) {
  const Eigen::Index n = base.selection_score.size();
  positions->resize(static_cast<size_t>(n));
  file_rows->resize(static_cast<size_t>(n));
  size_t used = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    (*positions)[used] = j;
    (*file_rows)[used] = in.rows[static_cast<size_t>(j)];
    used += base.selection_score(j) >= t && (!matched_only || base.matched(j) != 0);
  }
  positions->resize(used);
  file_rows->resize(used);
}

}  // namespace

Evaluation EvaluateOnGrid(const EvaluationInput& base, const EvaluationRows& in, const Artefact* artefact,
                          const std::string& artefact_path, const std::vector<double>& grid,
                          const EvaluationOptions& options, const Evaluation* detector) {
  if (artefact != nullptr) RequireFitsAt(*artefact, artefact_path, grid);
  const bool classification_artefact = artefact != nullptr && artefact->task() == Task::kClassification;
  const bool take_other = artefact != nullptr && detector != nullptr;
  if (take_other && detector->per_threshold.size() != grid.size())
    throw Error(ErrorCode::kOther, "EvaluateOnGrid: the detector's evaluation is of another grid");
  EvaluationOptions own = options;
  if (take_other) {
    own.classification_metrics = options.classification_metrics && classification_artefact;
    own.regression_metrics = options.regression_metrics && !classification_artefact;
  }
  std::vector<ThresholdResult> per_threshold(grid.size());
  tbb::parallel_for(size_t{0}, grid.size(), [&](size_t t) {
    // Only what the artefact changes is computed per threshold, and only for
    // the rows the threshold uses (the rest hold NaN, never read); the rest
    // of the input is shared, not copied.
    Eigen::ArrayXd confidence;
    BoxArray var;
    EvaluationOverrides overrides;
    if (artefact != nullptr) {
      const ThresholdFit& fit = *artefact->FitAt(grid[t]);  // checked above
      std::vector<Eigen::Index> positions, file_rows;
      const auto n = static_cast<Eigen::Index>(in.rows.size());
      if (classification_artefact) {
        UsedRows(base, in, grid[t], false, &positions, &file_rows);
        const Eigen::ArrayXd used = CalibratedConfidences(*artefact, fit, in.data, file_rows, in.path);
        confidence = Eigen::ArrayXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
        for (size_t k = 0; k < positions.size(); ++k)
          confidence(positions[k]) = used(static_cast<Eigen::Index>(k));
        overrides.confidence = &confidence;
      } else if (base.var || base.f32.var) {
        UsedRows(base, in, grid[t], true, &positions, &file_rows);
        const BoxArray used = CalibratedVariances(*artefact, fit, in.data, file_rows, in.path);
        var = BoxArray::Constant(n, kBoxDims, std::numeric_limits<double>::quiet_NaN());
        for (size_t k = 0; k < positions.size(); ++k)
          var.row(positions[k]) = used.row(static_cast<Eigen::Index>(k));
        overrides.var = &var;
      }
    }
    per_threshold[t] = EvaluateThreshold(base, grid[t], own, overrides);
    if (take_other) TakeFamily(detector->per_threshold[t], !classification_artefact, &per_threshold[t]);
  });
  return Summarise(std::move(per_threshold), in.data.num_classes());
}

}  // namespace calib
