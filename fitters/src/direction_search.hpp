// The search over the direction of a linear isotonic feature's weights
// (private to fitters/). For u = w_a f_a + w_b f_b + c, the isotonic map and
// its predictions are the same for u and s u + t with s > 0, so the loss at
// any point of the bounds box depends only on the angle of (w_a, w_b), or,
// where both weights are 0, is the constant map's. The minimum over the box
// is therefore the minimum over the angles the box holds (and the constant
// map's, if the box holds w_a = w_b = 0), whatever the intercept's bounds:
// one dimension instead of three (docs/fitting.md, docs/choices.md).
#pragma once

#include <array>
#include <optional>

#include "calib/definitions/maps.hpp"
#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/objective.hpp"

namespace calib::fit_internal {

struct DirectionSpace {
  int a = 0, b = 1, intercept = 2;  // parameter indices: the two weights, the intercept
  int dimension = 3;
  Bounds box;                        // the bounds of all parameters
  double theta_lo = 0.0, theta_hi = 0.0;  // the angles of (w_a, w_b) the box holds
  bool holds_origin = false;         // w_a = w_b = 0 (the constant map) lies in the box
};

// Where the reduction applies: an isotonic method whose traits give a linear
// feature with an intercept and exactly two weights. Otherwise nullopt (the
// full search runs).
std::optional<DirectionSpace> DirectionSpaceOf(const maps::MethodTraits& traits, const Bounds& box);

using Parameters = std::array<double, maps::kMaxParameters>;

// The canonical point of angle theta: the intercept at the box's value
// nearest 0; the weights (cos theta, sin theta) scaled by the factor nearest
// 1 that keeps them in the box (1 under the default bounds, where every
// direction's unit vector lies inside), clamped against rounding.
Parameters Representative(const DirectionSpace& s, double theta);
// Both weights 0, the intercept as above.
Parameters Origin(const DirectionSpace& s);
// The angle of a start point's weights, in [theta_lo, theta_hi]; the middle
// of the range when both are 0.
double AngleOf(const DirectionSpace& s, const std::vector<double>& start);

// The objective over the angle: inner's value at Representative(theta).
class DirectionObjective final : public Objective {
 public:
  DirectionObjective(const Objective& inner, const DirectionSpace& space) : inner_(inner), space_(space) {}
  int dimension() const override { return 1; }
  std::string name() const override { return inner_.name(); }
  double Value(const double* theta) const override {
    return inner_.Value(Representative(space_, *theta).data());
  }

 private:
  const Objective& inner_;
  const DirectionSpace& space_;
};

}  // namespace calib::fit_internal
