#include "calib/objectives/confidence_objectives.hpp"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "calib/error.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/objectives/density_order.hpp"
#include "calib/objectives/isotonic_feature_objective.hpp"

namespace calib {

std::string_view ConfidenceLossName(ConfidenceLoss loss) {
  return loss == ConfidenceLoss::kNll ? "nll" : "brier";
}

namespace {

// Whether the slice's rows are in order of |z| already.
bool InDensityOrder(const ConfidenceSlice& s) {
  for (Eigen::Index i = 1; i < s.size(); ++i)
    if (std::abs(s.z(i)) < std::abs(s.z(i - 1))) return false;
  return true;
}

ConfidenceSlice OrderedByDensity(const ConfidenceSlice& s) {
  const std::vector<Eigen::Index> order = DensityOrder(s.z.data(), s.size());
  ConfidenceSlice out;
  out.logit = s.logit(order);
  out.z = s.z(order);
  out.y = s.y(order);
  return out;
}

// The mean loss of a smooth map by the SIMD pass of the active instruction
// set (calib/kernels/kernels.hpp): one fused pass over the slice's columns.
//
// A density-aware map's tanh (xsimd's) takes a polynomial below |x| = 0.625
// and an exp above, and a batch that holds both computes both. So, as the
// MCA objective does, the objective sums a copy of its slice in order of |z|
// (stable): for any parameters tanh's argument then grows along the rows,
// and at most a few batches hold both kinds. On 1e5 rows at fitted
// parameters DA-TS's NLL pass went from 183-185 to 203-206 M rows/s, DA-PS's
// from 143-146 to 176-179 (BM_Objective_NllValue, in turn). The sum is the
// same loss over the same rows, added in another order: its last bits, and
// the fits' last digits, differ from a sum in the slice's own order
// (docs/choices.md, "Density-aware confidence objectives sum in order of |z|").
template <class Map>
class SmoothConfidenceObjective final : public Objective {
 public:
  static constexpr int kNumParams = Map::kTraits.num_params;

  SmoothConfidenceObjective(ConfidenceLoss loss, const ConfidenceSlice& slice, double gamma,
                            const kernels::KernelTable& table, std::size_t method)
      : ordered_(Map::kTraits.density_aware && !InDensityOrder(slice)
                     ? std::optional<ConfidenceSlice>(OrderedByDensity(slice))
                     : std::nullopt),
        loss_(loss), slice_(ordered_ ? *ordered_ : slice), gamma_(gamma),
        sum_(loss == ConfidenceLoss::kNll ? table.nll[method] : table.brier[method]) {}

  int dimension() const override { return kNumParams; }
  std::string name() const override { return std::string(ConfidenceLossName(loss_)); }

  double Value(const double* x) const override { return sum_(Rows(), gamma_, x, nullptr) / Count(); }

  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* x, double* gradient) const override {
    const double value = sum_(Rows(), gamma_, x, gradient);
    for (int j = 0; j < kNumParams; ++j) gradient[j] /= Count();
    return value / Count();
  }

 private:
  kernels::ConfidenceColumns Rows() const {
    return {slice_.logit.data(), slice_.z.data(), slice_.y.data(),
            static_cast<std::size_t>(slice_.size())};
  }
  double Count() const { return static_cast<double>(slice_.size()); }

  const std::optional<ConfidenceSlice> ordered_;  // the slice in order of |z|, if it was not
  ConfidenceLoss loss_;
  const ConfidenceSlice& slice_;
  double gamma_;
  kernels::ConfidenceSum sum_;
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
