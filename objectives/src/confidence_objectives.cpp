#include "calib/objectives/confidence_objectives.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include "calib/math.hpp"

namespace calib {

std::string_view ConfidenceLossName(ConfidenceLoss loss) {
  return loss == ConfidenceLoss::kNll ? "nll" : "brier";
}

namespace {

template <class Map>
class ParametricConfidenceObjective final : public Objective {
 public:
  ParametricConfidenceObjective(ConfidenceLoss loss, const ConfidenceSlice& slice, double gamma)
      : loss_(loss), slice_(slice), gamma_(gamma) {}

  int dimension() const override { return Map::kNumParams; }
  std::string name() const override { return std::string(ConfidenceLossName(loss_)); }

  double Value(const double* x) const override {
    return MeanConfidenceLoss<Map, double>(slice_, loss_, gamma_, x);
  }

  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* x, double* gradient) const override {
    constexpr int k = Map::kNumParams;
    double sum = 0.0, g[k] = {}, dm[k];
    const Eigen::Index n = slice_.size();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double l = slice_.logit(i), z = slice_.z(i), y = slice_.y(i);
      const double m = Map::Logit(x, l, z, gamma_);
      Map::Gradient(x, l, z, gamma_, dm);
      sum += ConfidenceLossOfLogit(loss_, m, y);
      const double s = math::Sigmoid(m);
      // d loss / dm: NLL s - y; Brier 2 (s - y) s (1 - s).
      const double dl = loss_ == ConfidenceLoss::kNll ? s - y : 2.0 * (s - y) * s * (1.0 - s);
      for (int j = 0; j < k; ++j) g[j] += dl * dm[j];
    }
    const double nd = static_cast<double>(n);
    for (int j = 0; j < k; ++j) gradient[j] = g[j] / nd;
    return sum / nd;
  }

 private:
  ConfidenceLoss loss_;
  const ConfidenceSlice& slice_;
  double gamma_;
};

double ClippedLoss(ConfidenceLoss loss, double s, double y) {
  const double c = std::clamp(s, 1e-6, 1.0 - 1e-6);
  if (loss == ConfidenceLoss::kNll) return y > 0.5 ? -std::log(c) : -std::log1p(-c);
  return (c - y) * (c - y);
}

class DaIrObjective final : public Objective {
 public:
  DaIrObjective(ConfidenceLoss loss, const ConfidenceSlice& slice) : loss_(loss), slice_(slice) {}
  int dimension() const override { return 3; }
  std::string name() const override { return std::string(ConfidenceLossName(loss_)); }

  double Value(const double* x) const override {
    const IsotonicMap map = FitDaIrMap(slice_, x);
    double sum = 0.0;
    const Eigen::Index n = slice_.size();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double u = DaIrFeature(x, math::Sigmoid(slice_.logit(i)), slice_.z(i));
      sum += ClippedLoss(loss_, map.Predict(u), slice_.y(i));
    }
    return sum / static_cast<double>(n);
  }

 private:
  ConfidenceLoss loss_;
  const ConfidenceSlice& slice_;
};

}  // namespace

IsotonicMap FitDaIrMap(const ConfidenceSlice& slice, const double* params) {
  std::vector<double> u(static_cast<size_t>(slice.size())), y(u.size());
  for (Eigen::Index i = 0; i < slice.size(); ++i) {
    u[static_cast<size_t>(i)] = DaIrFeature(params, math::Sigmoid(slice.logit(i)), slice.z(i));
    y[static_cast<size_t>(i)] = slice.y(i);
  }
  return FitIsotonic(u, y);
}

std::unique_ptr<Objective> MakeParametricConfidenceObjective(ClsMethod method,
                                                             ConfidenceLoss loss,
                                                             const ConfidenceSlice& slice,
                                                             double gamma) {
  switch (method) {
    case ClsMethod::kTS:
      return std::make_unique<ParametricConfidenceObjective<TsMap>>(loss, slice, gamma);
    case ClsMethod::kPS:
      return std::make_unique<ParametricConfidenceObjective<PsMap>>(loss, slice, gamma);
    case ClsMethod::kDATS:
      return std::make_unique<ParametricConfidenceObjective<DaTsMap>>(loss, slice, gamma);
    case ClsMethod::kDAPS:
      return std::make_unique<ParametricConfidenceObjective<DaPsMap>>(loss, slice, gamma);
    default:
      assert(false && "not a parametric method");
      return nullptr;
  }
}

std::unique_ptr<Objective> MakeDaIrObjective(ConfidenceLoss loss, const ConfidenceSlice& slice) {
  return std::make_unique<DaIrObjective>(loss, slice);
}

}  // namespace calib
