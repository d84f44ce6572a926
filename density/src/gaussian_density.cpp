#include "calib/density/gaussian_density.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "calib/density/log_sum_exp.hpp"
#include "calib/error.hpp"
#include "quadratic_forms.hpp"

namespace calib::density {
namespace {

constexpr double kLog2Pi = 1.8378770664093454835606594728112;

}  // namespace

std::optional<Eigen::MatrixXd> PrecisionCholesky(const Eigen::MatrixXd& cov) {
  if (!cov.allFinite()) return std::nullopt;
  const Eigen::LLT<Eigen::MatrixXd> llt(cov);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Eigen::MatrixXd lower = llt.matrixL();
  // Eigen's LLT stops only at a non-positive pivot; a tiny positive one
  // still gives a factor whose inverse overflows.
  const Eigen::Index d = cov.rows();
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(d, d);
  lower.triangularView<Eigen::Lower>().solveInPlace(inverse);
  if (!inverse.allFinite()) return std::nullopt;
  return Eigen::MatrixXd(inverse.transpose());
}

double LogSumExp(const double* v, Eigen::Index count) {
  return LogSumExpOf(count, [v](long k) { return v[k]; });
}

GaussianMixtureDensity::GaussianMixtureDensity(GaussianMixtureParameters parameters,
                                               const std::string& what, bool invalid_data)
    : parameters_(std::move(parameters)) {
  const auto k_count = static_cast<Eigen::Index>(parameters_.covariances.size());
  log_det_.resize(k_count);
  for (Eigen::Index k = 0; k < k_count; ++k) {
    auto upper = PrecisionCholesky(parameters_.covariances[static_cast<size_t>(k)]);
    if (!upper) {
      throw Error(invalid_data ? ErrorCode::kInvalidData : ErrorCode::kFitFailed,
                  what + ": the covariance of component " + std::to_string(k) +
                      " has no Cholesky factor (it is not positive definite)");
    }
    log_det_(k) = upper->diagonal().array().log().sum();
    precision_cholesky_.push_back(std::make_shared<const detail::UpperTriangle>(*upper));
  }
}

void GaussianMixtureDensity::ComponentLogDensities(const double* rows, Eigen::Index count,
                                                   bool weighted, double* out) const {
  const Eigen::Index k_count = log_det_.size();
  const auto d = static_cast<double>(dims());
  Eigen::VectorXd squared(count);
  for (Eigen::Index k = 0; k < k_count; ++k) {
    const Eigen::VectorXd mu = parameters_.means.row(k).transpose();
    precision_cholesky_[static_cast<size_t>(k)]->QuadraticForms(rows, count, mu.data(), squared.data());
    const double log_weight = weighted ? std::log(parameters_.weights(k)) : 0.0;
    for (Eigen::Index i = 0; i < count; ++i) {
      out[i * k_count + k] = -0.5 * (d * kLog2Pi + squared(i)) + log_det_(k) + log_weight;
    }
  }
}

void GaussianMixtureDensity::LogDensity(const double* rows, Eigen::Index count, double* out) const {
  const Eigen::Index k_count = log_det_.size();
  Eigen::VectorXd per_component(count * k_count);
  ComponentLogDensities(rows, count, true, per_component.data());
  for (Eigen::Index i = 0; i < count; ++i) out[i] = LogSumExp(per_component.data() + i * k_count, k_count);
}

ParameterSet GaussianMixtureDensity::Parameters() const {
  const Eigen::Index k_count = log_det_.size(), d = dims();
  ParameterSet p;
  p.arrays.push_back({"weights", {k_count}, parameters_.weights.array()});
  NamedArray means{"means", {k_count, d}, Eigen::ArrayXd(k_count * d)};
  for (Eigen::Index k = 0; k < k_count; ++k)
    for (Eigen::Index j = 0; j < d; ++j) means.values(k * d + j) = parameters_.means(k, j);
  p.arrays.push_back(std::move(means));
  NamedArray cov{"covariances", {k_count, d, d}, Eigen::ArrayXd(k_count * d * d)};
  for (Eigen::Index k = 0; k < k_count; ++k) {
    const Eigen::MatrixXd& c = parameters_.covariances[static_cast<size_t>(k)];
    for (Eigen::Index i = 0; i < d; ++i)
      for (Eigen::Index j = 0; j < d; ++j) cov.values((k * d + i) * d + j) = c(i, j);
  }
  p.arrays.push_back(std::move(cov));
  return p;
}

std::unique_ptr<GaussianMixtureDensity> GaussianMixtureDensity::Load(const ParameterSet& p,
                                                                     Eigen::Index dims,
                                                                     const std::string& what) {
  const NamedArray* weights = nullptr;
  for (const NamedArray& a : p.arrays) {
    if (a.name == "weights") weights = &a;
  }
  if (!weights || weights->shape.size() != 1 || weights->shape[0] < 1) {
    ThrowInvalidData(what + ": array 'weights' is missing or not one-dimensional");
  }
  const Eigen::Index k_count = weights->shape[0];
  const NamedArray& means = p.Get("means", {k_count, dims}, what);
  const NamedArray& cov = p.Get("covariances", {k_count, dims, dims}, what);
  GaussianMixtureParameters g;
  g.weights = weights->values.matrix();
  double total = 0;
  for (Eigen::Index k = 0; k < k_count; ++k) {
    if (!(g.weights(k) > 0) || !std::isfinite(g.weights(k))) {
      ThrowInvalidData(what + ": array 'weights', entry " + std::to_string(k) +
                       " is not a positive number");
    }
    total += g.weights(k);
  }
  if (std::abs(total - 1.0) > 1e-9) ThrowInvalidData(what + ": array 'weights' does not sum to 1");
  if (!means.values.allFinite()) ThrowInvalidData(what + ": array 'means' holds a value that is not finite");
  g.means = Eigen::Map<const RowMatrixXd>(means.values.data(), k_count, dims);
  for (Eigen::Index k = 0; k < k_count; ++k) {
    Eigen::MatrixXd c(dims, dims);
    for (Eigen::Index i = 0; i < dims; ++i)
      for (Eigen::Index j = 0; j < dims; ++j) c(i, j) = cov.values((k * dims + i) * dims + j);
    if (c != c.transpose()) {
      ThrowInvalidData(what + ": array 'covariances', component " + std::to_string(k) +
                       " is not symmetric");
    }
    g.covariances.push_back(std::move(c));
  }
  return std::make_unique<GaussianMixtureDensity>(std::move(g), what, true);
}

}  // namespace calib::density
