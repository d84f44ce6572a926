// Regression (variance) calibrators of DESIGN section 6, applied to each of
// the seven outputs separately: v is sigma^2 for x, y, z, l, w, h and the
// concentration kappa for yaw, d the ego distance, z the standardised density
// deviation. Maps are templated so that Ceres can differentiate them, with
// analytic gradients dv'/dtheta for the gradient routes.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/detections.hpp"
#include "calib/parametric_maps.hpp"

namespace calib {

enum class RegMethod { kDepth, kTS, kDATS };
inline constexpr RegMethod kAllRegMethods[] = {RegMethod::kDepth, RegMethod::kTS, RegMethod::kDATS};

std::string_view RegMethodName(RegMethod m);  // "Depth", "TS", "DA-TS"
std::optional<RegMethod> ParseRegMethod(std::string_view text);
bool IsDensityAware(RegMethod m);
const std::vector<std::string>& ParameterNames(RegMethod m);  // per output

// Calibrated outputs are floored here so that they stay strictly positive
// (only Depth's affine law can reach it, at distances where a d + b <= 0).
inline constexpr double kMinCalibratedVariance = 1e-12;

// Depth: v' = a d + b (the predicted v is ignored).
struct DepthVarMap {
  static constexpr int kNumParams = 2;
  template <typename T>
  static T Output(const T* p, double /*v*/, double d, double /*z*/, double /*gamma*/) {
    return p[0] * d + p[1];
  }
  static void Gradient(const double*, double, double d, double, double, double* dv) {
    dv[0] = d;
    dv[1] = 1.0;
  }
};

// TS: v' = v / T.
struct TsVarMap {
  static constexpr int kNumParams = 1;
  template <typename T>
  static T Output(const T* p, double v, double, double, double) {
    return v / p[0];
  }
  static void Gradient(const double* p, double v, double, double, double, double* dv) {
    dv[0] = -v / (p[0] * p[0]);
  }
};

// DA-TS: v' = (s v + b) phi(s_sigma z).
struct DaTsVarMap {
  static constexpr int kNumParams = 3;
  template <typename T>
  static T Output(const T* p, double v, double, double z, double gamma) {
    return (p[0] * v + p[1]) * Phi(gamma, T(p[2] * z));
  }
  static void Gradient(const double* p, double v, double, double z, double gamma, double* dv) {
    const double phi = Phi(gamma, p[2] * z);
    dv[0] = v * phi;
    dv[1] = phi;
    dv[2] = (p[0] * v + p[1]) * PhiPrime(gamma, p[2] * z) * z;
  }
};

// One parameter set per output.
struct RegressionCalibrator {
  RegMethod method = RegMethod::kTS;
  double gamma = 0.3;
  std::array<std::vector<double>, kBoxDims> params;

  // Calibrated sigma^2 (or kappa for yaw) of output k.
  double Apply(int k, double v, double ego_dist, double z) const;
};

}  // namespace calib
