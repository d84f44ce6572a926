#include "calib/density/gda.hpp"

#include <array>
#include <cstdlib>
#include <string>

#include "calib/error.hpp"

namespace calib::density {
namespace {

constexpr Eigen::Index kBlockRows = 256;

std::vector<double> MakeSchedule() {
  std::vector<double> s = {0.0, std::numeric_limits<double>::min()};
  // DDU: [10 ** exp for exp in range(-308, 0)], the doubles nearest 10^exp.
  for (int e = -308; e <= -1; ++e) s.push_back(std::strtod(("1e" + std::to_string(e)).c_str(), nullptr));
  return s;
}

GaussianMixtureParameters WithJitter(const MeanCovariance& ml, double jitter) {
  GaussianMixtureParameters g;
  g.weights = Eigen::VectorXd::Ones(1);
  g.means = ml.mean.transpose();
  Eigen::MatrixXd cov = ml.covariance;
  cov.diagonal().array() += jitter;
  g.covariances.push_back(std::move(cov));
  return g;
}

}  // namespace

std::span<const double> JitterSchedule() {
  static const std::vector<double> schedule = MakeSchedule();
  return schedule;
}

MeanCovariance MaximumLikelihoodGaussian(const ClassRows& x) {
  const Eigen::Index d = x.features.cols(), n = x.size();
  RowMatrixXd block(kBlockRows, d);
  auto for_each_block = [&](auto f) {
    for (Eigen::Index begin = 0; begin < n; begin += kBlockRows) {
      const Eigen::Index count = std::min(kBlockRows, n - begin);
      for (Eigen::Index i = 0; i < count; ++i) {
        const Eigen::Index row = x.rows[static_cast<size_t>(begin + i)];
        x.features.CopyRows(row, 1, block.row(i).data());
      }
      f(block.topRows(count));
    }
  };
  MeanCovariance out;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(d);
  for_each_block([&](const auto& rows) {
    for (Eigen::Index i = 0; i < rows.rows(); ++i) sum += rows.row(i).transpose();
  });
  out.mean = sum / static_cast<double>(n);
  Eigen::MatrixXd scatter = Eigen::MatrixXd::Zero(d, d);
  for_each_block([&](const auto& rows) {
    const Eigen::MatrixXd centred = (rows.rowwise() - out.mean.transpose()).transpose();
    scatter.selfadjointView<Eigen::Lower>().rankUpdate(centred);
  });
  scatter.triangularView<Eigen::StrictlyUpper>() = scatter.transpose();
  out.covariance = scatter / static_cast<double>(n);
  return out;
}

std::optional<size_t> FirstWorkingJitter(const Eigen::MatrixXd& cov, size_t from) {
  const std::span<const double> schedule = JitterSchedule();
  for (size_t k = from; k < schedule.size(); ++k) {
    Eigen::MatrixXd jittered = cov;
    jittered.diagonal().array() += schedule[k];
    if (PrecisionCholesky(jittered)) return k;
  }
  return std::nullopt;
}

GdaDensity::GdaDensity(MeanCovariance ml, size_t jitter_index, const std::string& what)
    : GaussianMixtureDensity(WithJitter(ml, JitterSchedule()[jitter_index]), what),
      ml_covariance_(std::move(ml.covariance)),
      jitter_index_(jitter_index) {
  set_notes({{"jitter", jitter()}});
}

void GdaDensity::SetJitterIndex(size_t jitter_index, const std::string& what) {
  MeanCovariance ml{parameters().means.row(0).transpose(), ml_covariance_};
  static_cast<GaussianMixtureDensity&>(*this) =
      GaussianMixtureDensity(WithJitter(ml, JitterSchedule()[jitter_index]), what);
  jitter_index_ = jitter_index;
  set_notes({{"jitter", jitter()}});
}

}  // namespace calib::density
