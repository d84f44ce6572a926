// The order by density deviation that density-aware objectives keep their
// rows in.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace calib {

// The positions [0, n) of z in order of |z|, ties in their own order: the
// order the objectives of a density-aware map (the MCA of the variances, the
// NLL and Brier of the confidences) keep their rows in, since xsimd's tanh
// then computes one of its two branches for most batches. A fit that builds
// several slices of the same rows puts them in this order once
// (fit_regression.cpp); the objective then uses the slice as it is.
std::vector<Eigen::Index> DensityOrder(const double* z, Eigen::Index n);

}  // namespace calib
