// Special functions used across calib. Boost.Math is called with one
// project-wide policy that keeps doubles in double (its default promotes to
// long double and is several times slower); see src/math.cpp.
#pragma once

#include <cmath>

#include "calib/definitions/scalar.hpp"

namespace calib::math {

inline constexpr double kPi = 3.14159265358979323846;

// Numerically stable logistic function (the one definition, maps::Sigmoid).
inline double Sigmoid(double logit) { return maps::Sigmoid(logit); }

// Wraps an angle to [-pi, pi).
inline double WrapAngle(double a) {
  const double two_pi = 2.0 * kPi;
  double w = a - two_pi * std::floor((a + kPi) / two_pi);
  // Rounding can land exactly on +pi; the interval is half-open.
  if (w >= kPi) w -= two_pi;
  if (w < -kPi) w = -kPi;
  return w;
}

// Standard normal CDF and quantile (quantile(0) = -inf, quantile(1) = +inf).
double NormalCdf(double x);
double NormalQuantile(double p);

// CDF of the chi-square distribution with `dof` degrees of freedom.
double ChiSquareCdf(double x, double dof);

}  // namespace calib::math
