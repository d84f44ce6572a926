#include "calib/objectives/isotonic_feature_objective.hpp"

#include <array>
#include <string>
#include <vector>

#include "calib/error.hpp"

namespace calib {
namespace {

template <class Map>
IsotonicMap FitOnFeature(const ConfidenceSlice& slice, const double* params) {
  std::vector<double> u(static_cast<size_t>(slice.size())), y(u.size());
  for (Eigen::Index i = 0; i < slice.size(); ++i) {
    u[static_cast<size_t>(i)] = Map::Feature(params, slice.logit(i), slice.z(i));
    y[static_cast<size_t>(i)] = slice.y(i);
  }
  return FitIsotonic(u, y);
}

double ClippedNllLoss(double s, double y) { return ClippedConfidenceLoss(ConfidenceLoss::kNll, s, y); }
double ClippedBrierLoss(double s, double y) { return ClippedConfidenceLoss(ConfidenceLoss::kBrier, s, y); }

// The outer objective of an isotonic map of a parametrised feature: no gradient.
template <class Map>
class IsotonicFeatureObjective final : public Objective {
 public:
  static constexpr int kNumParams = Map::kTraits.num_params;
  static constexpr int kIntercept = Map::kTraits.linear_feature_intercept;

  IsotonicFeatureObjective(ConfidenceLoss loss, const ConfidenceSlice& slice)
      : loss_(loss == ConfidenceLoss::kNll ? &ClippedNllLoss : &ClippedBrierLoss),
        name_(ConfidenceLossName(loss)),
        slice_(slice),
        y_(slice.y.data(), slice.y.data() + slice.size()) {
    if constexpr (kIntercept >= 0) {
      // A feature linear in its parameters: the terms f_j once, from the
      // map's own Feature at the unit vectors, instead of the map per row and
      // evaluation (DA-IR: p = sigmoid(l) and z).
      const auto n = static_cast<size_t>(slice.size());
      for (int j = 0; j < kNumParams; ++j) {
        if (j == kIntercept) continue;
        std::array<double, kNumParams> unit{};
        unit[static_cast<size_t>(j)] = 1.0;
        auto& f = terms_[static_cast<size_t>(j)];
        f.resize(n);
        for (size_t i = 0; i < n; ++i) {
          const auto r = static_cast<Eigen::Index>(i);
          f[i] = Map::Feature(unit.data(), slice.logit(r), slice.z(r));
        }
      }
    }
  }
  int dimension() const override { return kNumParams; }
  std::string name() const override { return name_; }

  double Value(const double* x) const override {
    // Per thread: DE evaluates its first population in parallel.
    thread_local IsotonicWorkspace work;
    thread_local std::vector<double> u;
    const auto n = static_cast<size_t>(slice_.size());
    u.resize(n);
    if constexpr (kIntercept >= 0) {
      // Term by term in parameter order, as Map::Feature adds them, so that
      // u is the map's feature to the bit (0 + a is a).
      std::fill(u.begin(), u.end(), 0.0);
      for (int j = 0; j < kNumParams; ++j) {
        const double c = x[j];
        if (j == kIntercept) {
          for (size_t i = 0; i < n; ++i) u[i] += c;
        } else {
          const double* f = terms_[static_cast<size_t>(j)].data();
          for (size_t i = 0; i < n; ++i) u[i] += c * f[i];
        }
      }
    } else {
      for (size_t i = 0; i < n; ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        u[i] = Map::Feature(x, slice_.logit(r), slice_.z(r));
      }
    }
    return IsotonicInSampleLoss(u, y_, loss_, &work) / static_cast<double>(n);
  }

 private:
  ConfidenceLossFunction loss_;
  std::string name_;
  const ConfidenceSlice& slice_;
  std::vector<double> y_;
  std::array<std::vector<double>, static_cast<size_t>(kNumParams)> terms_;
};

}  // namespace

IsotonicMap FitIsotonicOfFeature(ClsMethod method, const ConfidenceSlice& slice,
                                 const double* params) {
  return maps::VisitMap(method, [&](auto tag) -> IsotonicMap {
    using Map = typename decltype(tag)::type;
    if constexpr (Map::kTraits.kind == maps::FitKind::kIsotonic) {
      return FitOnFeature<Map>(slice, params);
    } else {
      throw Error(ErrorCode::kOther,
                  std::string(Map::kTraits.name) + " is not an isotonic method");
    }
  });
}

std::unique_ptr<Objective> MakeIsotonicFeatureObjective(ClsMethod method, ConfidenceLoss loss,
                                                        const ConfidenceSlice& slice) {
  return maps::VisitMap(method, [&](auto tag) -> std::unique_ptr<Objective> {
    using Map = typename decltype(tag)::type;
    constexpr maps::MethodTraits t = Map::kTraits;
    if constexpr (t.kind == maps::FitKind::kIsotonic && t.num_params > 0) {
      return std::make_unique<IsotonicFeatureObjective<Map>>(loss, slice);
    } else {
      ThrowUsage(std::string(t.name) + " has no parametrised isotonic feature to search");
    }
  });
}

}  // namespace calib
