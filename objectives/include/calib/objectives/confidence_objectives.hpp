// NLL and Brier objectives of the confidence calibrators over a slice of
// calibration detections (DESIGN sections 6 and 7).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string_view>

#include "calib/calibrators.hpp"
#include "calib/objectives/objective.hpp"
#include "calib/parametric_maps.hpp"

namespace calib {

enum class ConfidenceLoss { kNll, kBrier };
std::string_view ConfidenceLossName(ConfidenceLoss loss);

// The detections one calibrator is fitted on, gathered contiguously.
struct ConfidenceSlice {
  Eigen::ArrayXd logit;
  Eigen::ArrayXd z;  // standardised density deviation; zeros when unused
  Eigen::ArrayXd y;  // matched, as 0.0 / 1.0
  Eigen::Index size() const { return logit.size(); }
};

// Per-detection loss of a calibrated logit m against outcome y, written so
// that Ceres Jets pass through it. NLL is the exact -log sigmoid form
// softplus(m) - y m (no clipping: smooth everywhere); Brier is
// (sigmoid(m) - y)^2.
template <typename T>
T ConfidenceLossOfLogit(ConfidenceLoss loss, const T& m, double y) {
  using std::abs;
  using std::exp;
  using std::log1p;
  if (loss == ConfidenceLoss::kNll) {
    const T positive_part = m > 0.0 ? m : T(0.0);
    return positive_part + log1p(exp(-abs(m))) - y * m;
  }
  const T s = StableSigmoid(m);
  return (s - y) * (s - y);
}

// Mean loss of a parametric map over the slice, for any scalar type.
template <class Map, typename T>
T MeanConfidenceLoss(const ConfidenceSlice& slice, ConfidenceLoss loss, double gamma,
                     const T* params) {
  T sum(0.0);
  const Eigen::Index n = slice.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    sum += ConfidenceLossOfLogit(loss, Map::Logit(params, slice.logit(i), slice.z(i), gamma),
                                 slice.y(i));
  }
  return sum / static_cast<double>(n);
}

// The objective of a parametric method (TS, PS, DA-TS, DA-PS) with analytic
// gradients. The slice must outlive the objective.
std::unique_ptr<Objective> MakeParametricConfidenceObjective(ClsMethod method,
                                                             ConfidenceLoss loss,
                                                             const ConfidenceSlice& slice,
                                                             double gamma);

// DA-IR's outer objective: for (w_s, w_d, b) fit the isotonic map of
// u = w_s p + w_d z + b to y and score its NLL (clipped to [1e-6, 1 - 1e-6],
// as isotonic maps reach 0 and 1) or Brier on the same slice. No gradient.
std::unique_ptr<Objective> MakeDaIrObjective(ConfidenceLoss loss, const ConfidenceSlice& slice);

// The isotonic map of DA-IR for given outer parameters.
IsotonicMap FitDaIrMap(const ConfidenceSlice& slice, const double* params);

}  // namespace calib
