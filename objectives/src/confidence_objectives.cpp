#include "calib/objectives/confidence_objectives.hpp"

#include <string>
#include <vector>

#include "calib/error.hpp"
#include "calib/objectives/isotonic_feature_objective.hpp"

namespace calib {

std::string_view ConfidenceLossName(ConfidenceLoss loss) {
  return loss == ConfidenceLoss::kNll ? "nll" : "brier";
}

namespace {

template <class Map>
class SmoothConfidenceObjective final : public Objective {
 public:
  static constexpr int kNumParams = Map::kTraits.num_params;

  SmoothConfidenceObjective(ConfidenceLoss loss, const ConfidenceSlice& slice, double gamma)
      : loss_(loss), slice_(slice), gamma_(gamma) {}

  int dimension() const override { return kNumParams; }
  std::string name() const override { return std::string(ConfidenceLossName(loss_)); }

  double Value(const double* x) const override {
    return MeanConfidenceLoss<Map, double>(slice_, loss_, gamma_, x);
  }

  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* x, double* gradient) const override {
    double sum = 0.0, g[kNumParams] = {}, dm[kNumParams];
    const Eigen::Index n = slice_.size();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double l = slice_.logit(i), z = slice_.z(i), y = slice_.y(i);
      const double m = Map::Logit(x, l, z, gamma_);
      Map::Gradient(x, l, z, gamma_, dm);
      sum += ConfidenceLossOfLogit(loss_, m, y);
      const double s = maps::Sigmoid(m);
      // d loss / dm: NLL s - y; Brier 2 (s - y) s (1 - s).
      const double dl = loss_ == ConfidenceLoss::kNll ? s - y : 2.0 * (s - y) * s * (1.0 - s);
      for (int j = 0; j < kNumParams; ++j) g[j] += dl * dm[j];
    }
    const double nd = static_cast<double>(n);
    for (int j = 0; j < kNumParams; ++j) gradient[j] = g[j] / nd;
    return sum / nd;
  }

 private:
  ConfidenceLoss loss_;
  const ConfidenceSlice& slice_;
  double gamma_;
};

}  // namespace

std::unique_ptr<Objective> MakeConfidenceObjective(ClsMethod method, ConfidenceLoss loss,
                                                   const ConfidenceSlice& slice, double gamma) {
  return maps::VisitMap(method, [&](auto tag) -> std::unique_ptr<Objective> {
    using Map = typename decltype(tag)::type;
    constexpr maps::MethodTraits t = Map::kTraits;
    if constexpr (t.kind == maps::FitKind::kSmooth) {
      return std::make_unique<SmoothConfidenceObjective<Map>>(loss, slice, gamma);
    } else if constexpr (t.kind == maps::FitKind::kIsotonic && t.num_params > 0) {
      return MakeIsotonicFeatureObjective(method, loss, slice);
    } else {
      ThrowUsage(std::string(t.name) + " is fitted in closed form; it has no objective to search");
    }
  });
}

}  // namespace calib
