// The frame bootstrap in calib sweep (--bootstrap B; DESIGN section 14):
// each split's frames resampled once, and every job's evaluation of the
// split computed on those resamples, so that each metrics file carries the
// intervals of its figures and the paired comparisons the tables mark: the
// artefact against the uncalibrated detector, and a density-aware method
// against its naive method of the same task, scope and grid (another job of
// the same sweep, evaluated on the same resamples).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calib/artefact.hpp"
#include "calib/evaluate.hpp"
#include "calib/evaluate_bootstrap.hpp"

namespace calib::app {

// The `bootstrap` member of a metrics file's fingerprint: the settings, and
// where the file compares its artefact with a naive job's, that job's id and
// fit fingerprint (its comparisons change with that fit).
nlohmann::json SweepBootstrapFingerprint(const BootstrapOptions& options, const std::string& naive_id,
                                         const nlohmann::json& naive_fit);

// The naive method's evaluation that a density-aware job's file compares
// with: evaluation `index` of the split's EvaluateBootstrap.
struct NaiveEvaluation {
  size_t index = 0;
  std::string id;
  const Artefact* artefact = nullptr;
  const Evaluation* evaluation = nullptr;
};

// Adds to metrics document `doc` of evaluation `index` (0 the detector, whose
// evaluation is `detector`) `intervals`, and with an artefact `comparisons`
// (against the detector, then against `naive` where given), and `bootstrap`.
void AddSweepBootstrapToJson(const EvaluateBootstrap& boot, size_t index, const std::string& id,
                             const Artefact* artefact, const Evaluation& e, const Evaluation& detector,
                             const NaiveEvaluation* naive, nlohmann::json* doc);

}  // namespace calib::app
