// The expected cost of the frame bootstrap of one evaluation (calib/
// bootstrap.hpp), for the sweep's order and time estimate beside the fits'
// (calib/fitters/fit_cost.hpp) and the evaluations' own: it never changes a
// result. libcalib/src/bootstrap_cost.cpp says how the constants were
// measured and how to measure them again.
#pragma once

#include <cstdint>
#include <optional>

#include "calib/definitions/artefact_model.hpp"

namespace calib {

// Expected seconds of the bootstrap of one evaluation of `rows` detections
// at `thresholds` thresholds with `replicates` resamples (0: none, no cost):
// of the uncalibrated detector (no task; one set of per-frame statistics
// serves every threshold, both families), or of an artefact of `task` (its
// own family, one set of statistics a threshold).
double ExpectedBootstrapSeconds(std::int64_t rows, std::size_t thresholds, int replicates,
                                std::optional<Task> task);

}  // namespace calib
