#include "report/density_histogram.hpp"

#include <algorithm>

#include "calib/math.hpp"

namespace calib::report {
namespace {

// numpy.linspace(0, 1, kDensityBins + 1)[k]: k times the step, the last edge 1.
double Edge(int k) { return k == kDensityBins ? 1.0 : k * (1.0 / kDensityBins); }

// numpy.histogram's bin of q in [0, 1] for uniform bins: the scaled index,
// then moved by one where it lies on the wrong side of its edges.
int BinOf(double q) {
  int b = std::min(static_cast<int>(q * kDensityBins), kDensityBins - 1);
  if (q < Edge(b)) --b;
  else if (b != kDensityBins - 1 && q >= Edge(b + 1)) ++b;
  return b;
}

}  // namespace

std::vector<double> DensityCounts(const Detections& d, const std::vector<Eigen::Index>& rows, double t) {
  std::vector<double> counts(kDensityBins, 0.0);
  for (Eigen::Index i : rows) {
    if (math::Sigmoid(d.logit(i)) < t) continue;
    counts[static_cast<size_t>(BinOf(std::clamp((*d.density)(i), 0.0, 1.0)))] += 1;
  }
  return counts;
}

}  // namespace calib::report
