// The exact minimum of the miscalibration area over one scale factor of the
// calibrated outputs (docs/fitting.md, "auto on the MCA"). Multiplying every
// output w by f multiplies every squared standardised residual by 1 / f (by
// f for a concentration), so each row leaves each level's interval at one
// factor: the area is piecewise constant in f with those breakpoints, and a
// sweep over the breakpoints in order finds its minimum exactly. Regression
// TS is such a scale (v / T), and every map's output can be scaled
// (maps.hpp, ScaleOutput).
#pragma once

#include <cstdint>
#include <span>

#include "calib/metrics.hpp"

namespace calib {

struct OutputScale {
  double factor = 1.0;  // the multiplier of the outputs
  double value = 0.0;   // the MCA in percent at that factor, from the counts
  std::int64_t breakpoints = 0;  // the breakpoints the sweep passed
};

// `squared`: each row's squared standardised residual r^2 / w (r^2 w for a
// concentration) at factor 1, non-negative (NaN counts as never covered).
// The factor is searched in [lo, hi] (0 < lo < hi); where the minimum holds
// on an interval, its geometric midpoint is returned (an end of [lo, hi] if
// it holds there), away from the breakpoints where a row's rounding decides.
OutputScale BestOutputScale(std::span<const double> squared, bool concentration, double lo, double hi,
                            McaVariant variant);

}  // namespace calib
