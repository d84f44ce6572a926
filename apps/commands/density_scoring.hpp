// Scoring detections with a density model (DESIGN section 13), shared by
// calib density score, calib match --density-model and the sweep's
// estimator comparison: the model read with its fingerprint, the check
// that the detections' classes are the model's, and the normalised density
// of their queries.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/density/model.hpp"
#include "calib/detections.hpp"

namespace calib::app {

// A density model file, read and fingerprinted (its sha256 and estimator,
// what a scored density records).
struct ScoringModel {
  density::DensityModel model;
  DensityModelRef ref;
  std::string path;
};
ScoringModel ReadScoringModel(const std::string& path);

// Refuses (invalid data) detections of other classes than the model's: the
// same names, or as many classes when the model's training file named none
// ("0", "1", ...). `data` names the detections in the message.
void CheckModelClasses(const ScoringModel& m, const std::vector<std::string>& class_names,
                       const std::string& data);

// Section 13's density of each query row under its label's class.
Eigen::ArrayXd ScoreQueries(const ScoringModel& m, const density::FeatureView& queries,
                            const std::vector<int>& labels, const density::FeatureSource& source);

// The model calib density fit makes: `estimator` with `settings` and `seed`
// fitted on the training features file `features` (/features/query,
// /features/label), its input's path and sha256 recorded.
density::DensityModel FitModelOnFile(const std::string& features, const density::EstimatorDefinition& estimator,
                                     const density::Settings& settings, std::uint64_t seed);

// Scores the detections `d` read from the detections file `data` (their
// queries from its /detections/query, or `features` at the rows of
// /detections/prediction_index) and writes `out`, a copy of `data` with
// /detections/density naming the model (atomically; a z_dens removed).
// `data_name` names the detections in messages. Returns the density.
Eigen::ArrayXd ScoreIntoCopy(const ScoringModel& m, const Detections& d, const std::filesystem::path& data,
                             const std::string& data_name, const std::optional<std::filesystem::path>& features,
                             const std::filesystem::path& out);

}  // namespace calib::app
