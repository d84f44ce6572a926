#include "direction_search.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace calib::fit_internal {
namespace {

constexpr double kPi = std::numbers::pi;

// An angle in (-pi, pi].
double Wrap(double t) {
  while (t > kPi) t -= 2 * kPi;
  while (t <= -kPi) t += 2 * kPi;
  return t;
}

double Clamp(const Bounds& box, int j, double v) {
  return std::clamp(v, box.lower[static_cast<size_t>(j)], box.upper[static_cast<size_t>(j)]);
}

}  // namespace

std::optional<DirectionSpace> DirectionSpaceOf(const maps::MethodTraits& traits, const Bounds& box) {
  if (traits.kind != maps::FitKind::kIsotonic || traits.linear_feature_intercept < 0 ||
      traits.num_params != 3)
    return std::nullopt;
  DirectionSpace s;
  s.dimension = traits.num_params;
  s.intercept = traits.linear_feature_intercept;
  int w[2], k = 0;
  for (int j = 0; j < traits.num_params; ++j)
    if (j != s.intercept) w[k++] = j;
  s.a = w[0];
  s.b = w[1];
  s.box = box;
  const double a_lo = box.lower[static_cast<size_t>(s.a)], a_hi = box.upper[static_cast<size_t>(s.a)];
  const double b_lo = box.lower[static_cast<size_t>(s.b)], b_hi = box.upper[static_cast<size_t>(s.b)];
  s.holds_origin = a_lo <= 0.0 && 0.0 <= a_hi && b_lo <= 0.0 && 0.0 <= b_hi;
  if (a_lo < 0.0 && 0.0 < a_hi && b_lo < 0.0 && 0.0 < b_hi) {
    // The origin inside the rectangle of weights: every direction.
    s.theta_lo = -kPi;
    s.theta_hi = kPi;
    return s;
  }
  // Otherwise the rectangle lies in a closed half-plane through the origin,
  // and its directions form the arc between its extreme corners, seen from
  // its centre's direction (which is not 0: the origin is not inside).
  const double centre = std::atan2(0.5 * (b_lo + b_hi), 0.5 * (a_lo + a_hi));
  double lo = 0.0, hi = 0.0;
  for (double ca : {a_lo, a_hi})
    for (double cb : {b_lo, b_hi}) {
      if (ca == 0.0 && cb == 0.0) continue;
      const double d = Wrap(std::atan2(cb, ca) - centre);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
  s.theta_lo = centre + lo;
  s.theta_hi = centre + hi;
  return s;
}

Parameters Representative(const DirectionSpace& s, double theta) {
  Parameters p{};
  p[static_cast<size_t>(s.intercept)] = Clamp(s.box, s.intercept, 0.0);
  const double d[2] = {std::cos(theta), std::sin(theta)};
  const int idx[2] = {s.a, s.b};
  // The scales r > 0 with r d inside the box, one weight at a time.
  double r_lo = 0.0, r_hi = HUGE_VAL;
  for (int k = 0; k < 2; ++k) {
    const double lo = s.box.lower[static_cast<size_t>(idx[k])], hi = s.box.upper[static_cast<size_t>(idx[k])];
    if (d[k] > 0.0) {
      r_lo = std::max(r_lo, lo / d[k]);
      r_hi = std::min(r_hi, hi / d[k]);
    } else if (d[k] < 0.0) {
      r_lo = std::max(r_lo, hi / d[k]);
      r_hi = std::min(r_hi, lo / d[k]);
    }
  }
  const double r = r_lo <= r_hi ? std::clamp(1.0, r_lo, r_hi) : 0.5 * (r_lo + r_hi);
  for (int k = 0; k < 2; ++k) p[static_cast<size_t>(idx[k])] = Clamp(s.box, idx[k], r * d[k]);
  return p;
}

Parameters Origin(const DirectionSpace& s) {
  Parameters p{};
  p[static_cast<size_t>(s.intercept)] = Clamp(s.box, s.intercept, 0.0);
  p[static_cast<size_t>(s.a)] = 0.0;
  p[static_cast<size_t>(s.b)] = 0.0;
  return p;
}

double AngleOf(const DirectionSpace& s, const std::vector<double>& start) {
  const double wa = start[static_cast<size_t>(s.a)], wb = start[static_cast<size_t>(s.b)];
  const double middle = 0.5 * (s.theta_lo + s.theta_hi);
  if (wa == 0.0 && wb == 0.0) return middle;
  // In the branch of the range: within pi of its middle.
  return std::clamp(middle + Wrap(std::atan2(wb, wa) - middle), s.theta_lo, s.theta_hi);
}

}  // namespace calib::fit_internal
