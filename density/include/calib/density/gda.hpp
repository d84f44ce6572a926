// Gaussian discriminant analysis as in Mukhoti et al.'s DDU: one
// full-covariance maximum-likelihood Gaussian per class (mean, covariance
// with divisor N), with a jitter eps I added to the covariance, eps the
// first entry of DDU's schedule [0, DBL_MIN, 1e-308, 1e-307, ..., 1e-1] for
// which the Cholesky factor exists.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "calib/density/estimator.hpp"
#include "calib/density/gaussian_density.hpp"

namespace calib::density {

// DDU's jitter schedule, in order (310 values).
std::span<const double> JitterSchedule();

// The maximum-likelihood mean and covariance (divisor N) of the rows,
// accumulated in row order a block of rows at a time (the rows are never
// held in double all at once).
struct MeanCovariance {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
};
MeanCovariance MaximumLikelihoodGaussian(const ClassRows& x);

// The index in JitterSchedule() of the first jitter at or after `from` for
// which cov + jitter I has a Cholesky factor, or nullopt.
std::optional<size_t> FirstWorkingJitter(const Eigen::MatrixXd& cov, size_t from = 0);

// One class's GDA density: the Gaussian of its ML estimate plus a jitter.
class GdaDensity : public GaussianMixtureDensity {
 public:
  GdaDensity(MeanCovariance ml, size_t jitter_index, const std::string& what);
  double jitter() const { return JitterSchedule()[jitter_index_]; }
  size_t jitter_index() const { return jitter_index_; }
  // Uses another jitter of the schedule (one whose factor exists).
  void SetJitterIndex(size_t jitter_index, const std::string& what);
  const Eigen::MatrixXd& ml_covariance() const { return ml_covariance_; }

 private:
  Eigen::MatrixXd ml_covariance_;
  size_t jitter_index_;
};

}  // namespace calib::density
