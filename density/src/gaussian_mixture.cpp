#include "calib/density/gaussian_mixture.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

#include "calib/error.hpp"

namespace calib::density {
namespace {

constexpr Eigen::Index kBlockRows = 512;

Eigen::Index BlockCount(Eigen::Index n) { return (n + kBlockRows - 1) / kBlockRows; }

// sklearn's message for a component that lost its Cholesky factor, with
// calib's flag names.
[[noreturn]] void ThrowIllDefined(const std::string& what) {
  throw Error(ErrorCode::kFitFailed,
              what + ": the Gaussian mixture fit failed because a component has an ill-defined "
                     "covariance (singleton or collapsed samples); use fewer components "
                     "(--n-components) or a larger --reg-covar");
}

GaussianMixtureDensity MakeDensity(GaussianMixtureParameters p, const std::string& what) {
  for (const Eigen::MatrixXd& cov : p.covariances) {
    if (!PrecisionCholesky(cov)) ThrowIllDefined(what);
  }
  return GaussianMixtureDensity(std::move(p), what);
}

// The E step: log responsibilities into log_resp [n, K] and the mean of
// the rows' log-likelihoods (the lower bound), summed in row order.
double EStep(const RowMatrixXd& x, const GaussianMixtureDensity& density, Eigen::MatrixXd& log_resp) {
  const Eigen::Index n = x.rows(), k_count = density.parameters().weights.size();
  Eigen::VectorXd norm(n);
  tbb::parallel_for(Eigen::Index{0}, BlockCount(n), [&](Eigen::Index b) {
    const Eigen::Index begin = b * kBlockRows, count = std::min(kBlockRows, n - begin);
    RowMatrixXd weighted(count, k_count);
    density.ComponentLogDensities(x.row(begin).data(), count, true, weighted.data());
    for (Eigen::Index i = 0; i < count; ++i) {
      norm(begin + i) = LogSumExp(weighted.row(i).data(), k_count);
      log_resp.row(begin + i) = weighted.row(i).array() - norm(begin + i);
    }
  });
  double sum = 0;
  for (Eigen::Index i = 0; i < n; ++i) sum += norm(i);
  return sum / static_cast<double>(n);
}

// The component masses nk + 10 eps (sklearn's weights before normalising),
// means and covariances from responsibilities.
GaussianMixtureParameters Estimate(const RowMatrixXd& x, const Eigen::MatrixXd& resp, double reg_covar) {
  const Eigen::Index n = x.rows(), d = x.cols(), k_count = resp.cols();
  GaussianMixtureParameters p;
  p.weights = resp.colwise().sum().transpose().array() + 10 * std::numeric_limits<double>::epsilon();
  p.means = (resp.transpose() * x).array().colwise() / p.weights.array();
  p.covariances.assign(static_cast<size_t>(k_count), Eigen::MatrixXd());
  tbb::parallel_for(Eigen::Index{0}, k_count, [&](Eigen::Index k) {
    Eigen::MatrixXd scatter = Eigen::MatrixXd::Zero(d, d);
    for (Eigen::Index begin = 0; begin < n; begin += kBlockRows) {
      const Eigen::Index count = std::min(kBlockRows, n - begin);
      // sum_i r_ik (x_i - mu_k)(x_i - mu_k)^T as a rank update of the rows
      // scaled by sqrt(r_ik).
      const Eigen::MatrixXd scaled =
          ((x.middleRows(begin, count).rowwise() - p.means.row(k)).array().colwise() *
           resp.col(k).segment(begin, count).array().sqrt())
              .matrix()
              .transpose();
      scatter.selfadjointView<Eigen::Lower>().rankUpdate(scaled);
    }
    scatter.triangularView<Eigen::StrictlyUpper>() = scatter.transpose();
    scatter /= p.weights(k);
    scatter.diagonal().array() += reg_covar;
    p.covariances[static_cast<size_t>(k)] = std::move(scatter);
  });
  return p;
}

GaussianMixtureFit RunEm(const RowMatrixXd& x, GaussianMixtureParameters initial,
                         const GaussianMixtureOptions& options, const std::string& what) {
  GaussianMixtureFit fit;
  GaussianMixtureDensity density = MakeDensity(std::move(initial), what);
  Eigen::MatrixXd log_resp(x.rows(), options.components);
  double lower_bound = -std::numeric_limits<double>::infinity();
  for (int iteration = 1; iteration <= options.max_iter; ++iteration) {
    const double previous = lower_bound;
    const double mean_log_likelihood = EStep(x, density, log_resp);
    density = MakeDensity(MStep(x, log_resp.array().exp().matrix(), options.reg_covar), what);
    lower_bound = mean_log_likelihood;
    fit.iterations = iteration;
    if (std::abs(lower_bound - previous) < options.tol) {
      fit.converged = true;
      break;
    }
  }
  fit.lower_bound = lower_bound;
  fit.parameters = density.parameters();
  return fit;
}

}  // namespace

bool GaussianMixtureOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (components < 1) return fail("components must be at least 1");
  if (!(reg_covar >= 0) || !std::isfinite(reg_covar)) return fail("reg_covar must be a finite number >= 0");
  if (!(tol >= 0) || !std::isfinite(tol)) return fail("tol must be a finite number >= 0");
  if (max_iter < 1) return fail("max_iter must be at least 1");
  if (n_init < 1) return fail("n_init must be at least 1");
  KMeansOptions k = kmeans;
  k.clusters = components;
  return k.IsValid(why);
}

GaussianMixtureParameters MStep(const RowMatrixXd& x, const Eigen::MatrixXd& resp, double reg_covar) {
  GaussianMixtureParameters p = Estimate(x, resp, reg_covar);
  p.weights /= p.weights.sum();
  return p;
}

GaussianMixtureFit FitGaussianMixtureFromLabels(const RowMatrixXd& x, const Eigen::VectorXi& labels,
                                                const GaussianMixtureOptions& options,
                                                const std::string& what) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(what + ": Gaussian mixture options: " + why);
  if (labels.size() != x.rows() || (labels.size() > 0 && (labels.minCoeff() < 0 || labels.maxCoeff() >= options.components))) {
    ThrowUsage(what + ": the initial labels must be one per row, in [0, components)");
  }
  Eigen::MatrixXd resp = Eigen::MatrixXd::Zero(x.rows(), options.components);
  for (Eigen::Index i = 0; i < x.rows(); ++i) resp(i, labels(i)) = 1.0;
  GaussianMixtureParameters initial = Estimate(x, resp, options.reg_covar);
  initial.weights /= static_cast<double>(x.rows());
  return RunEm(x, std::move(initial), options, what);
}

GaussianMixtureFit FitGaussianMixture(const RowMatrixXd& x, const GaussianMixtureOptions& options,
                                      Rng& rng, const std::string& what) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(what + ": Gaussian mixture options: " + why);
  if (x.rows() < options.components) {
    throw Error(ErrorCode::kFitFailed, what + ": " + std::to_string(x.rows()) + " queries cannot fit " +
                                           std::to_string(options.components) + " components");
  }
  KMeansOptions kmeans = options.kmeans;
  kmeans.clusters = options.components;
  GaussianMixtureFit best;
  bool have_best = false;
  for (int init = 0; init < options.n_init; ++init) {
    const KMeansResult k = KMeans(x, kmeans, rng);
    GaussianMixtureFit fit = FitGaussianMixtureFromLabels(x, k.labels, options, what);
    if (!have_best || fit.lower_bound > best.lower_bound) {
      best = std::move(fit);
      have_best = true;
    }
  }
  return best;
}

}  // namespace calib::density
