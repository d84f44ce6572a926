// The auto route on the MCA objective of a regression output (non-smooth,
// piecewise constant; docs/fitting.md has the measurements behind the
// choice per map).
#pragma once

#include <cstdint>
#include <vector>

#include "calib/fitters/fit_regression.hpp"

namespace calib::fit_internal {

FitResult FitAutoMca(const RegressionFitOptions& o, const VarianceSlice& slice, const Objective& objective,
                     const Bounds& bounds, const std::vector<double>& start, std::uint64_t seed,
                     const std::vector<std::vector<double>>& warm);

// The settings of that search, recorded in every fit record.
void AddAutoMcaSettings(const RegressionFitOptions& o, Settings* settings);

}  // namespace calib::fit_internal
