// calib report's density histogram: the detections of a split at or above
// the plotted threshold counted in fixed bins of their normalised density,
// as numpy.histogram(density, bins=20, range=(0, 1)) counts them (its edges
// k / 20 as numpy.linspace computes them, a value on an edge in the bin it
// starts, 1 in the last bin).
#pragma once

#include <vector>

#include "calib/detections.hpp"

namespace calib::report {

inline constexpr int kDensityBins = 20;

// The counts per bin of rows `rows` of `d` whose score (sigmoid of the
// logit) is at least `t`; densities outside [0, 1] are clipped into it.
std::vector<double> DensityCounts(const Detections& d, const std::vector<Eigen::Index>& rows, double t);

}  // namespace calib::report
