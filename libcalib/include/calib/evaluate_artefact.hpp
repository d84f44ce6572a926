// The evaluation of an artefact, shared by `calib evaluate`, `calib sweep`
// and the Python package: the metrics of some rows of a detections file at
// every threshold of a grid, as the detector gives them or calibrated by an
// artefact's fit at each threshold.
#pragma once

#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/bootstrap.hpp"
#include "calib/detections.hpp"
#include "calib/evaluate.hpp"

namespace calib {

struct EvaluationRows {
  const Detections& data;
  const std::string& path;  // named in error messages
  const std::vector<Eigen::Index>& rows;
};

// Thresholds run in parallel; the result does not depend on the thread
// count. `artefact` may be null (the uncalibrated detector). Throws a usage
// Error naming `artefact_path` when the artefact has no fit at a threshold,
// so no path dereferences a fit that is not there.
//
// An artefact's outputs are computed (and checked) for the rows a threshold
// uses only: the selected detections' confidences, the selected true
// positives' variances. `detector`, when not null, is this function's result
// for the same rows, grid and options without an artefact: the metric
// family the artefact does not change (regression for a classification
// artefact, and the reverse) is then copied from it instead of computed
// again; it is the same computation on the same inputs.
//
// With `bootstrap`, its `replicates` receive every figure on every resample
// as well (calib/bootstrap.hpp), from the same outputs of the artefact; the
// family an artefact leaves alone from `bootstrap->detector` (this
// function's replicates without an artefact), which must then be given.
struct GridBootstrap {
  const FrameIndex& frames;
  const Resamples& resamples;
  const ReplicateFigures* detector = nullptr;
  ReplicateFigures* replicates = nullptr;
};
Evaluation EvaluateOnGrid(const EvaluationInput& base, const EvaluationRows& in, const Artefact* artefact,
                          const std::string& artefact_path, const std::vector<double>& grid,
                          const EvaluationOptions& options, const Evaluation* detector = nullptr,
                          const GridBootstrap* bootstrap = nullptr);

// Whether `artefact` has a fit at every threshold of `grid`.
bool HasFitsAt(const Artefact& artefact, const std::vector<double>& grid);
// A usage Error naming `artefact_path` and the first threshold without a fit.
void RequireFitsAt(const Artefact& artefact, const std::string& artefact_path, const std::vector<double>& grid);

}  // namespace calib
