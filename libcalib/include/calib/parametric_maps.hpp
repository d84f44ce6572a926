// The parametric confidence maps of DESIGN section 6 as functions of the
// detector logit l and the standardised density deviation z. Each map gives
// the calibrated logit m(theta; l, z) (confidence = sigmoid(m)), templated so
// that Ceres can differentiate it, and its analytic gradient dm/dtheta for the
// fitters that use gradients. gamma is fixed during a fit.
#pragma once

#include <cmath>

namespace calib {

// phi_gamma(x) = 1 + gamma tanh(x) and its derivative.
template <typename T>
T Phi(double gamma, const T& x) {
  using std::tanh;
  return 1.0 + gamma * tanh(x);
}
inline double PhiPrime(double gamma, double x) {
  const double t = std::tanh(x);
  return gamma * (1.0 - t * t);
}

// Logistic function that never divides infinity by infinity, so that its
// automatic derivative stays finite for any argument.
template <typename T>
T StableSigmoid(const T& u) {
  using std::exp;
  if (u >= 0.0) return 1.0 / (1.0 + exp(-u));
  const T e = exp(u);
  return e / (1.0 + e);
}

// TS: m = l / T.
struct TsMap {
  static constexpr int kNumParams = 1;
  template <typename T>
  static T Logit(const T* p, double l, double /*z*/, double /*gamma*/) {
    return l / p[0];
  }
  static void Gradient(const double* p, double l, double, double, double* dm) {
    dm[0] = -l / (p[0] * p[0]);
  }
};

// PS: m = a l + b.
struct PsMap {
  static constexpr int kNumParams = 2;
  template <typename T>
  static T Logit(const T* p, double l, double /*z*/, double /*gamma*/) {
    return p[0] * l + p[1];
  }
  static void Gradient(const double*, double l, double, double, double* dm) {
    dm[0] = l;
    dm[1] = 1.0;
  }
};

// DA-TS: m = l / (T phi(s_T z)).
struct DaTsMap {
  static constexpr int kNumParams = 2;
  template <typename T>
  static T Logit(const T* p, double l, double z, double gamma) {
    return l / (p[0] * Phi(gamma, T(p[1] * z)));
  }
  static void Gradient(const double* p, double l, double z, double gamma, double* dm) {
    const double phi = Phi(gamma, p[1] * z);
    dm[0] = -l / (p[0] * p[0] * phi);
    dm[1] = -l / (p[0] * phi * phi) * PhiPrime(gamma, p[1] * z) * z;
  }
};

// DA-PS: m = a l phi(s_a z) + b phi(s_b z).
struct DaPsMap {
  static constexpr int kNumParams = 4;
  template <typename T>
  static T Logit(const T* p, double l, double z, double gamma) {
    return p[0] * l * Phi(gamma, T(p[2] * z)) + p[1] * Phi(gamma, T(p[3] * z));
  }
  static void Gradient(const double* p, double l, double z, double gamma, double* dm) {
    dm[0] = l * Phi(gamma, p[2] * z);
    dm[1] = Phi(gamma, p[3] * z);
    dm[2] = p[0] * l * PhiPrime(gamma, p[2] * z) * z;
    dm[3] = p[1] * PhiPrime(gamma, p[3] * z) * z;
  }
};

}  // namespace calib
