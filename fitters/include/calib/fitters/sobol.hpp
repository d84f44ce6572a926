// Sobol points for DE initialisation.
#pragma once

#include <vector>

#include "calib/rng.hpp"

namespace calib {

// Largest dimension with built-in direction numbers.
inline constexpr int kMaxSobolDimension = 16;

// The first n points (row-major, n x dim) of the Sobol sequence in [0, 1)^dim
// with direction numbers of Joe and Kuo, each dimension scrambled by a random
// digital shift drawn from `rng`. n a power of two keeps the points
// stratified: every projection has one point in each interval [k/n, (k+1)/n).
// dim <= kMaxSobolDimension.
std::vector<double> ScrambledSobol(int n, int dim, Rng& rng);

// Unscrambled points (for tests).
std::vector<double> SobolPoints(int n, int dim);

}  // namespace calib
