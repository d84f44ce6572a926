// The expected cost of fits: rows x expected evaluations x the cost of one
// row's evaluation, by method (its traits), objective and fitter. It orders
// work (largest first) and drives the sweep's time estimate; it never
// changes a result. The constants were calibrated from a measured sweep
// (fitters/src/fit_cost.cpp says which and how to redo it).
#pragma once

#include <cstdint>
#include <vector>

#include "calib/detections.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"

namespace calib {

// Expected seconds (on the machine of the calibration, one thread) of one
// fit of `rows` rows: one (threshold, class) of a classification artefact,
// or one output of one (threshold, class) of a regression artefact.
double ExpectedFitSeconds(const ClassificationFitOptions& options, std::int64_t rows);
double ExpectedFitSeconds(const RegressionFitOptions& options, std::int64_t rows);

// Expected seconds of a whole artefact's fits on `rows` of `d`: every
// threshold of the grid, global and (class-wise) every class fitted, with
// the rows each fit will use (classification: sigmoid(logit) >= t; regression:
// the true positives among them; classes below min_class_samples fall back).
double ExpectedArtefactSeconds(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const ClassificationFitOptions& options);
double ExpectedArtefactSeconds(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const RegressionFitOptions& options);

}  // namespace calib
