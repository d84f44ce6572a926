#include "calib/density.hpp"

#include <cmath>

namespace calib {
namespace {

std::optional<DensityStats> StatsOf(double mean, double sum_sq_dev, double n) {
  if (n < 2) return std::nullopt;
  const double sigma = std::sqrt(sum_sq_dev / n);
  if (!(sigma > 0.0)) return std::nullopt;
  return DensityStats{mean, sigma};
}

}  // namespace

DensityStandardiser FitDensityStandardiser(std::span<const int> labels,
                                           std::span<const double> density, int num_classes) {
  const auto classes = static_cast<size_t>(num_classes);
  std::vector<double> sum(classes, 0.0), count(classes, 0.0), dev(classes, 0.0);
  double all_sum = 0.0;
  for (size_t i = 0; i < labels.size(); ++i) {
    sum[static_cast<size_t>(labels[i])] += density[i];
    count[static_cast<size_t>(labels[i])] += 1.0;
    all_sum += density[i];
  }
  const double n = static_cast<double>(labels.size());
  const double all_mean = n > 0 ? all_sum / n : 0.0;
  double all_dev = 0.0;
  // Two passes (mean, then squared deviations) for accuracy.
  for (size_t i = 0; i < labels.size(); ++i) {
    const size_t c = static_cast<size_t>(labels[i]);
    const double d = density[i] - sum[c] / count[c];
    dev[c] += d * d;
    all_dev += (density[i] - all_mean) * (density[i] - all_mean);
  }
  DensityStandardiser out;
  out.pooled.mu = all_mean;
  out.pooled.sigma = n > 0 && all_dev > 0.0 ? std::sqrt(all_dev / n) : 1.0;
  out.per_class.resize(classes);
  for (size_t c = 0; c < classes; ++c) {
    out.per_class[c] = count[c] > 0 ? StatsOf(sum[c] / count[c], dev[c], count[c]) : std::nullopt;
  }
  return out;
}

}  // namespace calib
