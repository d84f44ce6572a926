// The inner loop of every Gaussian density: ||(x - mu) U||^2 for many rows x
// and one upper-triangular U. It is most of the time of scoring and of the
// EM's E-step, so it has one home.
#pragma once

#include <Eigen/Core>

namespace calib::density::detail {

// out[i] = sum_j (sum_{k <= j} (x_ik - mu_k) U_kj)^2 for `count` rows of x
// (row-major, count x d); U is d x d, only its upper triangle is read.
void UpperQuadraticForms(const double* rows, Eigen::Index count, Eigen::Index d, const double* mu,
                         const Eigen::MatrixXd& upper, double* out);

}  // namespace calib::density::detail
