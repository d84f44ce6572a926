// A mixture of K full-covariance Gaussians as one class's density: the
// parameters of GDA (K = 1) and of a fitted GMM. log q(z) is computed as
// scikit-learn's GaussianMixture.score_samples computes it: with the
// precision Cholesky factor U = L^-T (L the lower Cholesky factor of the
// covariance), log N(z) = -0.5 (D log 2 pi + ||(z - mu) U||^2) + sum log U_ii,
// then logsumexp_k(log N_k(z) + log w_k).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "calib/density/estimator.hpp"

namespace calib::density {
namespace detail {
class UpperTriangle;
}

struct GaussianMixtureParameters {
  Eigen::VectorXd weights;                   // [K], summing to 1
  RowMatrixXd means;                         // [K, D]
  std::vector<Eigen::MatrixXd> covariances;  // K of [D, D], as used (any jitter included)
};

// U = L^-T for the covariance `cov`, or nullopt when its Cholesky factor
// does not exist (a pivot is not positive, or not finite).
std::optional<Eigen::MatrixXd> PrecisionCholesky(const Eigen::MatrixXd& cov);

class GaussianMixtureDensity : public ClassDensity {
 public:
  // Throws Error(kFitFailed) (or, with `invalid_data`, kInvalidData) naming
  // `what` and the component when a covariance has no Cholesky factor.
  GaussianMixtureDensity(GaussianMixtureParameters parameters, const std::string& what,
                         bool invalid_data = false);

  Eigen::Index dims() const override { return parameters_.means.cols(); }
  void LogDensity(const double* rows, Eigen::Index count, double* out) const override;
  ParameterSet Parameters() const override;
  std::vector<FitNote> Notes() const override { return notes_; }

  const GaussianMixtureParameters& parameters() const { return parameters_; }
  // log N_k of each row for each component into out (count x K, row-major),
  // plus log w_k when `weighted`.
  void ComponentLogDensities(const double* rows, Eigen::Index count, bool weighted,
                             double* out) const;
  void set_notes(std::vector<FitNote> notes) { notes_ = std::move(notes); }

  // From the arrays "weights" [K], "means" [K, D], "covariances" [K, D, D].
  static std::unique_ptr<GaussianMixtureDensity> Load(const ParameterSet& p, Eigen::Index dims,
                                                      const std::string& what);

 private:
  GaussianMixtureParameters parameters_;
  // The precision Cholesky factors, in the SIMD pass's layout.
  std::vector<std::shared_ptr<const detail::UpperTriangle>> precision_cholesky_;
  Eigen::VectorXd log_det_;  // sum log diag(U_k)
  std::vector<FitNote> notes_;
};

// log(sum(exp(v))) over `count` values in order, as scipy's logsumexp: the
// maximum, then the sum of exp(v - max) (-inf when every value is -inf).
double LogSumExp(const double* v, Eigen::Index count);

}  // namespace calib::density
