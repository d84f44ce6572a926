// Slices drawn from known calibration maps, shared by the fitting tests: a
// test states the true map and the simulator draws the data it implies.
#pragma once

#include <cmath>
#include <cstdint>

#include "calib/calibrators.hpp"
#include "calib/math.hpp"
#include "calib/rng.hpp"

namespace calib::test {

// Outcomes drawn from a known calibrated logit true_logit(l, z): logits
// N(logit_mean, 2), z standard normal, y ~ Bernoulli(sigmoid(true_logit)).
template <typename F>
ConfidenceSlice SimulateConfidences(int n, std::uint64_t seed, double logit_mean, F true_logit) {
  Rng rng(seed);
  ConfidenceSlice s;
  s.logit.resize(n);
  s.z.resize(n);
  s.y.resize(n);
  for (int i = 0; i < n; ++i) {
    s.logit(i) = rng.Normal(logit_mean, 2.0);
    s.z(i) = rng.Normal();
    s.y(i) = rng.Uniform() < math::Sigmoid(true_logit(s.logit(i), s.z(i))) ? 1.0 : 0.0;
  }
  return s;
}

// Residuals drawn with the true variance truth(v, d, z) (a variance, for yaw
// too); the predicted standard deviation is log-normal around 0.3, v its
// square (its inverse square, a concentration, for yaw); ego distance
// uniform on [2, 60] m, z standard normal; yaw residuals wrapped to (-pi, pi].
template <typename F>
VarianceSlice SimulateVariances(int n, bool yaw, std::uint64_t seed, F truth) {
  Rng rng(seed);
  VarianceSlice s;
  s.yaw = yaw;
  s.v.resize(n);
  s.ego_dist.resize(n);
  s.z.resize(n);
  s.residual.resize(n);
  for (int i = 0; i < n; ++i) {
    s.ego_dist(i) = rng.Uniform(2, 60);
    s.z(i) = rng.Normal();
    const double sd = 0.3 * std::exp(rng.Normal(0, 0.4));
    s.v(i) = yaw ? 1 / (sd * sd) : sd * sd;
    const double r = rng.Normal(0, std::sqrt(truth(s.v(i), s.ego_dist(i), s.z(i))));
    s.residual(i) = yaw ? math::WrapAngle(r) : r;
  }
  return s;
}

}  // namespace calib::test
