// Fingerprints of a sweep's outputs (DESIGN section 9): a JSON object that
// names everything that made an output. A re-run keeps an output only when
// the fingerprint stored with it equals the one the run would write, and
// otherwise says which members differ ("thresholds changed").
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/evaluate.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"

namespace calib::app {

using Fingerprint = nlohmann::json;

// The manifest a sweep writes into its folder before its jobs: every
// metrics file the run (all its shards) makes, with the fingerprint it must
// carry. `calib report` shows those results and no others.
inline constexpr const char* kSweepRunFile = "sweep-run.json";
inline constexpr const char* kSweepRunSchema = "calib.sweep-run";

// A record a sweep wrote (a manifest, the estimator ablation's records),
// or null when the file is missing or not JSON: a record that cannot be
// read vouches for nothing.
nlohmann::json ReadRecordOrNull(const std::filesystem::path& path);

// The data a fit reads: the file's sha256 and its calibration part.
struct FitData {
  std::string sha256;
  double calib_fraction = 0.4;
};

// A fit: calib version, data, grid, method, scope, gamma, objective, and the
// settings of the route that fits it (fitter, seed and search options for DE
// and NLopt; Ceres's options where Ceres runs; none for the closed-form IR and
// HB). Thread counts are left out: results do not depend on them.
Fingerprint FitFingerprint(const ClassificationFitOptions& o, const FitData& data);
Fingerprint FitFingerprint(const RegressionFitOptions& o, const FitData& data);

// An evaluation: calib version, the split file's sha256, its part (and
// calibration fraction for a part of it), the grid, the evaluation options,
// and the fingerprint of the fit it applies (null for the uncalibrated
// detector). Not the artefact file's sha256: an artefact records its fit
// times, so identical refits differ in bytes but not in their parameters.
struct EvaluatedSplit {
  std::string sha256;
  std::string part;
  double calib_fraction = 0.4;
};
Fingerprint EvaluationFingerprint(const EvaluatedSplit& split, const std::vector<double>& thresholds,
                                  const EvaluationOptions& options, const Fingerprint& fit);

// Why `stored` does not match `wanted`, one phrase per differing member
// ("thresholds changed", "data changed (sha256)"; a changed fit gives the
// phrases of its own members); empty when they match.
std::vector<std::string> FingerprintDifferences(const Fingerprint& stored, const Fingerprint& wanted);

}  // namespace calib::app
