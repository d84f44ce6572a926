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

// Calls block(positions, file_rows) for the positions in the evaluated rows
// that threshold t selects (and, for `matched_only`, that are true
// positives) and their rows of the file, in order, a block of at most
// kUsedBlock at a time: an artefact's values are then computed a block at a
// time, and nothing but its result is of the input's size (with thresholds
// in parallel, whole lists took more than the input's arrays on 2.5 M
// detections). The positions are compacted without a branch (the selection
// follows no pattern a branch predictor could learn).
template <typename Block>
void ForUsedRows(const EvaluationInput& base, const EvaluationRows& in, double t, bool matched_only,
                 const Block& block) {
  constexpr size_t kUsedBlock = 4096;
  const Eigen::Index n = base.selection_score.size();
  // A block is handed on as soon as it is full, so a write (at `used`)
  // never reaches past its end.
  std::vector<Eigen::Index> positions(kUsedBlock), file_rows(kUsedBlock);
  size_t used = 0;
  const auto flush = [&] {
    positions.resize(used);
    file_rows.resize(used);
    block(positions, file_rows);
    positions.resize(kUsedBlock);
    file_rows.resize(kUsedBlock);
    used = 0;
  };
  for (Eigen::Index j = 0; j < n; ++j) {
    positions[used] = j;
    file_rows[used] = in.rows[static_cast<size_t>(j)];
    used += static_cast<size_t>((base.selection_score(j) >= t) &
                                (!matched_only | (base.matched(j) != 0)));
    if (used == kUsedBlock) flush();
  }
  if (used > 0) flush();
}

}  // namespace

Evaluation EvaluateOnGrid(const EvaluationInput& base, const EvaluationRows& in, const Artefact* artefact,
                          const std::string& artefact_path, const std::vector<double>& grid,
                          const EvaluationOptions& options, const Evaluation* detector,
                          const GridBootstrap* bootstrap) {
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
  if (bootstrap != nullptr) {
    if (bootstrap->replicates == nullptr || (artefact != nullptr && bootstrap->detector == nullptr))
      throw Error(ErrorCode::kOther, "EvaluateOnGrid: a bootstrap needs its replicates (and the detector's)");
    if (artefact == nullptr) {
      *bootstrap->replicates = BootstrapEvaluate(base, bootstrap->frames, bootstrap->resamples, grid, options);
    } else {
      *bootstrap->replicates = ReplicateFigures(bootstrap->resamples.replicates(), grid.size());
    }
  }
  // The bootstrap of an artefact's outputs, at threshold t (its own family).
  const auto bootstrap_threshold = [&](size_t t, const EvaluationOverrides& overrides) {
    if (bootstrap == nullptr || artefact == nullptr) return;
    EvaluationOptions family = options;
    family.classification_metrics = options.classification_metrics && classification_artefact;
    family.regression_metrics = options.regression_metrics && !classification_artefact;
    BootstrapThreshold(base, bootstrap->frames, bootstrap->resamples, grid, t, family, overrides,
                       bootstrap->replicates);
  };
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
      const auto n = static_cast<Eigen::Index>(in.rows.size());
      // The artefact's inputs are checked at every threshold, whether or not
      // it uses a row (applying it checks them only when it does).
      CheckArtefactInputs(*artefact, fit, in.data, in.path);
      if (classification_artefact) {
        if (in.data.logit.size() == 0 && n > 0) {
          throw Error(ErrorCode::kOther,
                      "EvaluateOnGrid: the detections' logits were taken into the input; build it "
                      "with MakeEvaluationInput(d, rows, ArtefactInputs{true, false})");
        }
        confidence = Eigen::ArrayXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
        ForUsedRows(base, in, grid[t], false, [&](const auto& positions, const auto& file_rows) {
          const Eigen::ArrayXd used = CalibratedConfidences(*artefact, fit, in.data, file_rows, in.path);
          for (size_t k = 0; k < positions.size(); ++k)
            confidence(positions[k]) = used(static_cast<Eigen::Index>(k));
        });
        overrides.confidence = &confidence;
      } else if (base.var || base.f32.var) {
        // The true positives' variances alone, in input order.
        Eigen::Index count = 0;
        for (Eigen::Index j = 0; j < n; ++j)
          count += (base.selection_score(j) >= grid[t]) & (base.matched(j) != 0);
        var.resize(count, kBoxDims);
        Eigen::Index at = 0;
        // The uncalibrated variances from the detections where they kept
        // them, else from the input, whose var is then theirs (taken by
        // MakeEvaluationInput: the same values at the input's positions).
        const bool from_detections = in.data.var || in.data.f32.var;
        if (!from_detections && base.variance_source != "var") {
          throw Error(ErrorCode::kOther,
                      "EvaluateOnGrid: the input's variances are " + base.variance_source +
                          " and the detections kept none; build the input with "
                          "MakeEvaluationInput(d, rows, ArtefactInputs{false, true})");
        }
        BoxArray block_var;
        ForUsedRows(base, in, grid[t], true, [&](const auto& positions, const auto& file_rows) {
          BoxArray used;
          if (from_detections) {
            used = CalibratedVariances(*artefact, fit, in.data, file_rows, in.path);
          } else {
            block_var.resize(static_cast<Eigen::Index>(positions.size()), kBoxDims);
            for (int k = 0; k < kBoxDims; ++k)
              for (size_t j = 0; j < positions.size(); ++j)
                block_var(static_cast<Eigen::Index>(j), k) =
                    base.var ? (*base.var)(positions[j], k)
                             : static_cast<double>((*base.f32.var)(positions[j], k));
            used = CalibratedVariances(*artefact, fit, in.data, file_rows, block_var, in.path);
          }
          var.middleRows(at, used.rows()) = used;
          at += used.rows();
        });
        overrides.true_positive_var = &var;
      }
    }
    per_threshold[t] = EvaluateThreshold(base, grid[t], own, overrides);
    if (take_other) TakeFamily(detector->per_threshold[t], !classification_artefact, &per_threshold[t]);
    bootstrap_threshold(t, overrides);
  });
  if (bootstrap != nullptr && artefact != nullptr) {
    bootstrap->replicates->TakeFamily(*bootstrap->detector, !classification_artefact);
    bootstrap->replicates->Summarise();
  }
  return Summarise(std::move(per_threshold), in.data.num_classes());
}

}  // namespace calib
