#include "calib/objectives/confidence_objectives.hpp"

#include <string>
#include <vector>

#include "calib/error.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/objectives/isotonic_feature_objective.hpp"

namespace calib {

std::string_view ConfidenceLossName(ConfidenceLoss loss) {
  return loss == ConfidenceLoss::kNll ? "nll" : "brier";
}

namespace {

// The mean loss of a smooth map by the SIMD pass of the active instruction
// set (simd/kernel_table.hpp): one fused pass over the slice's columns.
template <class Map>
class SmoothConfidenceObjective final : public Objective {
 public:
  static constexpr int kNumParams = Map::kTraits.num_params;

  SmoothConfidenceObjective(ConfidenceLoss loss, const ConfidenceSlice& slice, double gamma,
                            const kernels::KernelTable& table, std::size_t method)
      : loss_(loss), slice_(slice), gamma_(gamma),
        sum_(loss == ConfidenceLoss::kNll ? table.nll[method] : table.brier[method]),
        unless_above_(loss == ConfidenceLoss::kNll ? table.nll_unless_above[method]
                                                   : table.brier_unless_above[method]),
        with_hessian_(loss == ConfidenceLoss::kNll ? table.nll_hessian[method]
                                                   : table.brier_hessian[method]) {}

  int dimension() const override { return kNumParams; }
  std::string name() const override { return std::string(ConfidenceLossName(loss_)); }

  double Value(const double* x) const override { return sum_(Rows(), gamma_, x, nullptr) / Count(); }

  // The same bits as Value at or below bound (kernels.hpp).
  double ValueUnlessAbove(const double* x, double bound) const override {
    return unless_above_(Rows(), gamma_, x, bound);
  }

  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* x, double* gradient) const override {
    const double value = sum_(Rows(), gamma_, x, gradient);
    for (int j = 0; j < kNumParams; ++j) gradient[j] /= Count();
    return value / Count();
  }

  bool HasHessian() const override { return true; }

  double ValueGradientHessian(const double* x, double* gradient, double* hessian) const override {
    double packed[kNumParams * (kNumParams + 1) / 2];
    const double value = with_hessian_(Rows(), gamma_, x, gradient, packed);
    UnpackMeanHessian(kNumParams, packed, Count(), gradient, hessian);
    return value / Count();
  }

 private:
  kernels::ConfidenceColumns Rows() const {
    return {slice_.logit.data(), slice_.z.data(), slice_.y.data(),
            static_cast<std::size_t>(slice_.size())};
  }
  double Count() const { return static_cast<double>(slice_.size()); }

  ConfidenceLoss loss_;
  const ConfidenceSlice& slice_;
  double gamma_;
  kernels::ConfidenceSum sum_;
  kernels::ConfidenceMeanUnlessAbove unless_above_;
  kernels::ConfidenceSumWithHessian with_hessian_;
};

}  // namespace

std::unique_ptr<Objective> MakeConfidenceObjective(ClsMethod method, ConfidenceLoss loss,
                                                   const ConfidenceSlice& slice, double gamma) {
  return maps::VisitMap(method, [&](auto tag) -> std::unique_ptr<Objective> {
    using Map = typename decltype(tag)::type;
    constexpr maps::MethodTraits t = Map::kTraits;
    if constexpr (t.kind == maps::FitKind::kSmooth) {
      return std::make_unique<SmoothConfidenceObjective<Map>>(
          loss, slice, gamma, kernels::ActiveKernels(), static_cast<std::size_t>(method));
    } else if constexpr (t.kind == maps::FitKind::kIsotonic && t.num_params > 0) {
      return MakeIsotonicFeatureObjective(method, loss, slice);
    } else {
      ThrowUsage(std::string(t.name) + " is fitted in closed form; it has no objective to search");
    }
  });
}

}  // namespace calib
