#include "calib/objectives/variance_objectives.hpp"

#include <algorithm>
#include <array>
#include <vector>
#include <cmath>

namespace calib {

std::string_view VarianceLossName(VarianceLoss loss) {
  return loss == VarianceLoss::kMca ? "mca" : "gaussian-nll";
}

namespace {

// Coverage by level bucket: each detection's standardised residual goes to
// the first level whose interval holds it (CoverageBucket: a table lookup,
// confirmed against the exact half-widths). Measured on 36,000 rows
// (benchmarks/bench_fits.cpp): a binary search over squared half-widths took
// 3.06 ms, a guess from the error function 2.02 ms; see docs/benchmarks.md
// for the table's figure.
template <class Map>
class McaObjective final : public Objective {
 public:
  McaObjective(const VarianceSlice& s, double gamma, McaVariant variant)
      : s_(s), gamma_(gamma), variant_(variant), levels_(LevelsOf(variant)),
        abs_residual_(s.residual.abs()) {}
  int dimension() const override { return Map::kTraits.num_params; }
  std::string name() const override { return "mca"; }

  double Value(const double* p) const override {
    std::array<std::int64_t, 101> buckets{};
    const Eigen::Index n = s_.size();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double w = FlooredOutput<Map, double>(p, s_.v(i), s_.ego_dist(i), s_.z(i), gamma_);
      const double abs_r = s_.yaw ? abs_residual_(i) * std::sqrt(w) : abs_residual_(i) / std::sqrt(w);
      ++buckets[static_cast<size_t>(CoverageBucket(abs_r, levels_))];
    }
    return 100.0 * MiscalibrationAreaFromBuckets(buckets.data(), n, variant_);
  }

 private:
  const VarianceSlice& s_;
  double gamma_;
  McaVariant variant_;
  const CoverageLevels& levels_;
  Eigen::ArrayXd abs_residual_;
};

template <class Map>
class GaussianNllObjective final : public Objective {
 public:
  GaussianNllObjective(const VarianceSlice& s, double gamma) : s_(s), gamma_(gamma) {}
  int dimension() const override { return Map::kTraits.num_params; }
  std::string name() const override { return "gaussian-nll"; }
  double Value(const double* p) const override { return MeanGaussianNll<Map, double>(s_, gamma_, p); }
  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* p, double* gradient) const override {
    constexpr int k = Map::kTraits.num_params;
    double sum = 0.0, g[k] = {}, dw[k];
    for (Eigen::Index i = 0; i < s_.size(); ++i) {
      const double raw = Map::Output(p, s_.v(i), s_.ego_dist(i), s_.z(i), gamma_);
      const double w = maps::FloorVariance(raw);
      const double r = s_.residual(i);
      sum += GaussianNllOf(w, r, s_.yaw);
      if (raw <= maps::kMinCalibratedVariance) continue;  // flat at the floor
      const double dl = s_.yaw ? -0.5 / w + 0.5 * r * r : 0.5 / w - 0.5 * r * r / (w * w);
      Map::Gradient(p, s_.v(i), s_.ego_dist(i), s_.z(i), gamma_, dw);
      for (int j = 0; j < k; ++j) g[j] += dl * dw[j];
    }
    const double n = static_cast<double>(s_.size());
    for (int j = 0; j < k; ++j) gradient[j] = g[j] / n;
    return sum / n;
  }

 private:
  const VarianceSlice& s_;
  double gamma_;
};

template <class Map>
std::unique_ptr<Objective> Make(VarianceLoss loss, const VarianceSlice& s, double gamma,
                                McaVariant variant) {
  if (loss == VarianceLoss::kMca) return std::make_unique<McaObjective<Map>>(s, gamma, variant);
  return std::make_unique<GaussianNllObjective<Map>>(s, gamma);
}

}  // namespace

std::unique_ptr<Objective> MakeVarianceObjective(RegMethod method, VarianceLoss loss,
                                                 const VarianceSlice& slice, double gamma,
                                                 McaVariant variant) {
  return maps::VisitMap(method, [&](auto tag) {
    return Make<typename decltype(tag)::type>(loss, slice, gamma, variant);
  });
}

}  // namespace calib
