// NLL and Brier objectives of the confidence calibrators over a slice of
// calibration detections (DESIGN sections 6 and 7), for any method of the
// method table: smooth maps with analytic gradients, isotonic maps of a
// parametrised feature (DA-IR) as a derivative-free outer objective.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string_view>

#include "calib/calibrators.hpp"
#include "calib/definitions/maps.hpp"
#include "calib/objectives/objective.hpp"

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

// Per-detection loss of a calibrated logit m against outcome y, for any
// scalar type (Ceres Jets included): NLL in its exact softplus form (no
// clipping: smooth everywhere), or Brier (sigmoid(m) - y)^2.
template <typename T>
T ConfidenceLossOfLogit(ConfidenceLoss loss, const T& m, double y) {
  return loss == ConfidenceLoss::kNll ? maps::NllOfLogit(m, y) : maps::BrierOfLogit(m, y);
}

// Per-detection loss of a confidence s (clipped to [1e-6, 1 - 1e-6]): the
// objective of maps that reach 0 and 1.
inline double ClippedConfidenceLoss(ConfidenceLoss loss, double s, double y) {
  return loss == ConfidenceLoss::kNll ? maps::ClippedNll(s, y) : maps::ClippedBrier(s, y);
}

// Mean loss of a smooth map over the slice, for any parameter type: the
// scalar text the SIMD pass (kernels/src/simd) is tested against.
template <class Map, typename T>
T MeanConfidenceLoss(const ConfidenceSlice& slice, ConfidenceLoss loss, double gamma,
                     const T* params) {
  T sum(0.0);
  const Eigen::Index n = slice.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    sum += ConfidenceLossOfLogit(loss, T(Map::Logit(params, slice.logit(i), slice.z(i), gamma)),
                                 slice.y(i));
  }
  return sum / static_cast<double>(n);
}

// The objective of method `method` over the slice: for a smooth method the
// mean loss with analytic gradients; for an isotonic map of a parametrised
// feature (DA-IR) the loss of the isotonic map fitted, for each candidate,
// on the feature. Methods fitted in closed form (IR, HB) have none: kUsage.
// The slice must outlive the objective.
std::unique_ptr<Objective> MakeConfidenceObjective(ClsMethod method, ConfidenceLoss loss,
                                                   const ConfidenceSlice& slice, double gamma);

// The isotonic map of an isotonic method for given feature parameters.
IsotonicMap FitIsotonicOfFeature(ClsMethod method, const ConfidenceSlice& slice,
                                 const double* params);

}  // namespace calib
