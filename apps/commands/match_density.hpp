// calib match --density-model: the matched predictions' queries scored by a
// density model while matching (DESIGN sections 11 and 13).
#pragma once

#include <optional>
#include <string>

#include "calib/matching.hpp"
#include "commands/density_scoring.hpp"

namespace calib::app {

// Writes section 13's density of every kept prediction's query into
// `detections` (density, and the model that scored it), from `query` (the
// kept predictions' features, row for row); a z_dens carried
// by the predictions is dropped (it would take precedence over the new
// density). `queries_name` names the queries' dataset in messages. Returns
// what it replaced, for the command's report ("" when nothing).
std::string ScoreMatchedQueries(const ScoringModel& model, const std::string& queries_name,
                                const std::optional<QueryArray>& query, Detections* detections);

}  // namespace calib::app
