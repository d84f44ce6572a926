// The default threshold grid. Grid text (`0.3`, `0.1,0.3`, `0.05:0.60:0.05`)
// is flag text and is read by the CLI (ParseThresholdGrid in
// apps/options/flag_text.hpp); the libraries take the grid as doubles.
#pragma once

#include <vector>

namespace calib {

// The paper's grid 0.05, 0.10, ..., 0.60, each rounded to 12 decimals so that
// it holds the same doubles as the decimal literals.
std::vector<double> DefaultThresholds();

}  // namespace calib
