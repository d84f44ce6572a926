// The inner loop of every Gaussian density: ||(x - mu) U||^2 for many rows x
// and one upper-triangular U, on the run-time dispatched SIMD pass of
// calib/kernels/density_kernels.hpp. It is most of the time of scoring and
// of the EM's E-step, so it has one home.
#pragma once

#include <Eigen/Core>
#include <memory>

namespace calib::density::detail {

// U copied once into the pass's layout (row-major, rows padded to a multiple
// of 8 values, 64-byte aligned, zero below the diagonal).
class UpperTriangle {
 public:
  explicit UpperTriangle(const Eigen::MatrixXd& upper);
  // out[i] = sum_j (sum_{k <= j} (x_ik - mu_k) U_kj)^2 for `count` rows of x
  // (row-major, count x d).
  void QuadraticForms(const double* rows, Eigen::Index count, const double* mu, double* out) const;

 private:
  struct Free {
    void operator()(double* p) const;
  };
  std::unique_ptr<double[], Free> values_;
  std::size_t d_ = 0, stride_ = 0;
};

}  // namespace calib::density::detail
