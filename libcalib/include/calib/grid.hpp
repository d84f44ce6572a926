// Threshold grids: `0.3`, a list `0.1,0.3`, or a range `0.05:0.60:0.05`.
#pragma once

#include <string_view>
#include <vector>

namespace calib {

// The paper's grid 0.05, 0.10, ..., 0.60.
std::vector<double> DefaultThresholds();

// Parses GRID. Range points are start + k * step for k = 0, 1, ... while the
// point does not exceed stop (with a 1e-9 allowance so that 0.60 is kept),
// each rounded to 12 decimals so that 0.05:0.60:0.05 yields the same doubles
// as writing 0.05,0.1,...,0.6 by hand. Throws a usage Error naming `flag`
// when the text is malformed or a value lies outside [0, 1].
std::vector<double> ParseThresholdGrid(std::string_view text, std::string_view flag);

}  // namespace calib
