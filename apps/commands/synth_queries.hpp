// calib synth's query features (--query-features, --query-dim): the
// features of one cached split, and the training features file.
#pragma once

#include <filesystem>
#include <string>

#include "calib/detections.hpp"
#include "calib/raw_boxes.hpp"
#include "calib/simulate.hpp"

namespace calib::app {

// The [N, dim] queries of the cached split `d` (corruption, severity).
QueryArray SplitQueries(const Detections& d, const SimulationOptions& sim, int dim, int corruption, int severity);

// Writes DIR/features/train.h5 (the training true positives' features) and
// returns synth's line about it.
std::string WriteTrainingFeatures(const std::filesystem::path& dir, const SimulationOptions& sim, int dim);

}  // namespace calib::app
