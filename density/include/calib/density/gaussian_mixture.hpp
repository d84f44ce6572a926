// A Gaussian mixture fitted by EM with scikit-learn 1.2 GaussianMixture's
// semantics (covariance_type "full"): responsibilities initialised from
// k-means labels, then E and M steps until the mean log-likelihood (the
// lower bound) changes by less than tol, at most max_iter times; the M step
// adds reg_covar to every covariance's diagonal and 10 DBL_EPSILON to every
// component's mass; with n_init > 1 the run with the highest lower bound is
// kept. The parameters are those of the last M step, as sklearn keeps them.
#pragma once

#include <string>

#include "calib/density/gaussian_density.hpp"
#include "calib/density/kmeans.hpp"

namespace calib::density {

struct GaussianMixtureOptions {
  int components = 1;
  double reg_covar = 1e-6;
  double tol = 1e-3;
  int max_iter = 100;
  int n_init = 1;
  KMeansOptions kmeans;  // clusters is set to `components`

  bool IsValid(std::string* why) const;
};

struct GaussianMixtureFit {
  GaussianMixtureParameters parameters;
  int iterations = 0;
  bool converged = false;
  double lower_bound = 0;  // the mean log-likelihood of the last E step
};

// The M step on responsibilities resp [n, K] (rows x): sklearn's
// _estimate_gaussian_parameters with the weights normalised.
GaussianMixtureParameters MStep(const RowMatrixXd& x, const Eigen::MatrixXd& resp, double reg_covar);

// EM from one-hot responsibilities of `labels` (values in [0, K)): what
// GaussianMixture does after its k-means. Throws Error(kFitFailed) naming
// `what` when a covariance loses its Cholesky factor.
GaussianMixtureFit FitGaussianMixtureFromLabels(const RowMatrixXd& x, const Eigen::VectorXi& labels,
                                                const GaussianMixtureOptions& options,
                                                const std::string& what);

// k-means, then EM, n_init times, the best kept.
GaussianMixtureFit FitGaussianMixture(const RowMatrixXd& x, const GaussianMixtureOptions& options,
                                      Rng& rng, const std::string& what);

}  // namespace calib::density
