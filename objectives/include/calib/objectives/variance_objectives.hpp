// MCA and Gaussian-NLL objectives of the variance calibrators over the true
// positives of one regression output (DESIGN sections 5-7).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string_view>
#include <vector>

#include "calib/metrics.hpp"
#include "calib/objectives/objective.hpp"
#include "calib/calibrators.hpp"
#include "calib/definitions/maps.hpp"

namespace calib {

enum class VarianceLoss { kMca, kGaussianNll };
std::string_view VarianceLossName(VarianceLoss loss);  // "mca", "gaussian-nll"

// True positives of one output, gathered contiguously.
struct VarianceSlice {
  Eigen::ArrayXd v;         // predicted sigma^2 (kappa for yaw)
  Eigen::ArrayXd ego_dist;  // zeros when unused
  Eigen::ArrayXd z;         // zeros when unused
  Eigen::ArrayXd residual;  // gt - mu (wrapped to [-pi, pi) for yaw)
  bool yaw = false;         // v is a concentration
  Eigen::Index size() const { return v.size(); }
};

// The calibrated output with its positivity floor, for any scalar type.
template <class Map, typename T>
T FlooredOutput(const T* p, double v, double d, double z, double gamma) {
  return maps::FloorVariance(T(Map::Output(p, v, d, z, gamma)));
}

// The scalar text of the "gaussian-nll" objective, for any parameter type:
// the reference the SIMD pass (kernels/src/simd) is tested against.
template <class Map, typename T>
T MeanGaussianNll(const VarianceSlice& s, double gamma, const T* p) {
  T sum(0.0);
  for (Eigen::Index i = 0; i < s.size(); ++i)
    sum += maps::GaussianNllOf(FlooredOutput<Map, T>(p, s.v(i), s.ego_dist(i), s.z(i), gamma), s.residual(i), s.yaw);
  return sum / static_cast<double>(s.size());
}

// MCA (in percent) of the calibrated output: one pass, no allocation, the
// coverage counted per level bucket. No gradient. For TS and DA-TS a float32
// pass settles most rows' buckets and the double pass the rest, so the value
// has the bits of the double pass alone (docs/choices.md).
// Gaussian NLL: with analytic gradients.
// The slice must outlive the objective and stay unchanged while it lives
// (the MCA objective reads it, or a copy in order of |z| when a density-aware
// map's slice is not in that order, and keeps a float32 copy).
std::unique_ptr<Objective> MakeVarianceObjective(RegMethod method, VarianceLoss loss,
                                                 const VarianceSlice& slice, double gamma,
                                                 McaVariant variant = McaVariant::kDesign);

// The positions [0, n) of z in order of |z|, ties in their own order: the
// order the MCA objective of a density-aware map keeps its rows in (xsimd's
// tanh then computes one of its two branches for most batches). A fit that
// builds several slices of the same rows puts them in this order once
// (fit_regression.cpp); the objective then uses the slice as it is.
std::vector<Eigen::Index> DensityOrder(const double* z, Eigen::Index n);

// The float32 pass's relative margin for TS or DA-TS at gamma: four times a
// bound of its standardised residual's relative error against the double
// pass's (exposed for the tests, which check the bound itself).
float McaFloatPassMargin(RegMethod method, double gamma);
// Whether the MCA objective of `method` takes the float32 pass for these
// rows (checked once, when the objective is made) and for these parameters
// and gamma (checked at each evaluation): where the bound holds. Exposed
// for the tests, which check that they exercise the pass.
bool McaFloatPassTakesRows(RegMethod method, const VarianceSlice& slice);
bool McaFloatPassTakesParams(RegMethod method, const double* params, double gamma);

}  // namespace calib
