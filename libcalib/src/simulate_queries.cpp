#include "calib/simulate_queries.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "calib/error.hpp"
#include "calib/rng.hpp"

namespace calib {
namespace {

constexpr int kNumClasses = 10;
// The manifold's geometry is the detector's, not the data's: drawn from a
// fixed seed, whatever --seed is.
constexpr std::uint64_t kGeometrySeed = 0x71756572;  // "quer"
constexpr double kCentreSpread = 2.0;   // class centres ~ N(0, 2^2 I)
constexpr double kMeanDensity = 0.7;    // typical in-distribution density
constexpr double kBaseNoise = 0.35;     // off-manifold noise at density 1
constexpr double kNoiseGrowth = 0.9;    // its growth as the density falls to 0
constexpr double kDrift = 2.5;          // drift off the manifold per unit of density below 0.7

// A random direction of length `length`.
Eigen::VectorXd Direction(Rng& rng, int dim, double length) {
  Eigen::VectorXd v(dim);
  for (int j = 0; j < dim; ++j) v(j) = rng.Normal();
  return v * (length / v.norm());
}

// One class's manifold: centre m, spanning directions a and b, curvature
// direction k, and the direction w low density drifts along.
struct ClassManifold {
  Eigen::VectorXd centre, a, b, curve, drift;
};

std::vector<ClassManifold> Manifolds(int dim) {
  std::vector<ClassManifold> out;
  for (int c = 0; c < kNumClasses; ++c) {
    Rng rng(kGeometrySeed, static_cast<std::uint64_t>(c));
    ClassManifold m;
    m.centre = Eigen::VectorXd(dim);
    for (int j = 0; j < dim; ++j) m.centre(j) = kCentreSpread * rng.Normal();
    m.a = Direction(rng, dim, 1.0);
    m.b = Direction(rng, dim, 0.8);
    m.curve = Direction(rng, dim, 0.8);
    m.drift = Direction(rng, dim, 1.0);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace

QueryArray SimulateQueries(const Eigen::ArrayXi& label, const Eigen::ArrayXd& density, int dim,
                           std::uint64_t seed, std::uint64_t stream) {
  if (dim < 1 || dim > kMaxQueryDim) {
    ThrowUsage("simulation: the query dimension must lie in [1, " + std::to_string(kMaxQueryDim) + "]");
  }
  if (label.size() != density.size()) ThrowUsage("simulation: one density per label");
  const std::vector<ClassManifold> manifolds = Manifolds(dim);
  Rng rng(seed, stream);
  QueryArray out(label.size(), dim);
  Eigen::VectorXd x(dim);
  for (Eigen::Index i = 0; i < label.size(); ++i) {
    const ClassManifold& m = manifolds[static_cast<size_t>(std::clamp(label(i), 0, kNumClasses - 1))];
    const double q = std::clamp(density(i), 0.0, 1.0);
    const double u = rng.Normal(), v = rng.Normal();
    const double noise = kBaseNoise + kNoiseGrowth * (1.0 - q);
    x = m.centre + u * m.a + v * m.b + (u * u - 1.0) * m.curve + kDrift * std::max(0.0, kMeanDensity - q) * m.drift;
    for (int j = 0; j < dim; ++j) x(j) += noise * rng.Normal();
    out.row(i) = x.cast<float>().transpose();
  }
  return out;
}

TrainingQueries SimulateTrainingQueries(const SimulationOptions& options, int dim) {
  const Detections d = SimulateTrainingSplit(options);
  std::vector<Eigen::Index> tp;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if (d.matched(i)) tp.push_back(i);
  Eigen::ArrayXi label(static_cast<Eigen::Index>(tp.size()));
  Eigen::ArrayXd density(label.size());
  TrainingQueries out;
  for (size_t j = 0; j < tp.size(); ++j) {
    label(static_cast<Eigen::Index>(j)) = d.label(tp[j]);
    density(static_cast<Eigen::Index>(j)) = (*d.density)(tp[j]);
    out.label.push_back(d.label(tp[j]));
  }
  out.query = SimulateQueries(label, density, dim, options.seed, QueryStream(-1, 0, false) + 50);
  return out;
}

std::uint64_t QueryStream(int corruption, int severity, bool raw) {
  // Streams 200.. (cached splits) and 300.. (raw): apart from the splits'
  // own 0..24 and 50 (training) and the raw splits' 100..124.
  const std::uint64_t split = corruption < 0 ? 0 : static_cast<std::uint64_t>(1 + 3 * corruption + (severity - 1));
  return (raw ? 300 : 200) + split;
}

}  // namespace calib
