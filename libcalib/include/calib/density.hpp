// Density standardisation of DESIGN section 4: z = (q' - mu_c) / sigma_c with
// the mean and standard deviation of `density` over the calibration
// detections of class c at the threshold. The statistics travel in the
// artefact so that test and shifted splits use calibration statistics.
#pragma once

#include <optional>
#include <span>
#include <vector>

namespace calib {

struct DensityStats {
  double mu = 0.0;
  double sigma = 1.0;
};

struct DensityStandardiser {
  // Per class; std::nullopt where the class had fewer than two calibration
  // detections or zero spread, which then use `pooled`.
  std::vector<std::optional<DensityStats>> per_class;
  // Over all calibration detections at the threshold.
  DensityStats pooled;

  // The statistics class `label` is standardised with: its own, or pooled.
  const DensityStats& StatsOf(int label) const {
    const auto& s = per_class[static_cast<size_t>(label)];
    return s ? *s : pooled;
  }

  double Z(int label, double density) const {
    const DensityStats& use = StatsOf(label);
    return (density - use.mu) / use.sigma;
  }
};

// Statistics from the calibration rows (labels and densities of equal
// length): the population standard deviation (divisor n). A pooled spread of
// zero (or no rows at all) gives sigma = 1 so that z stays finite.
DensityStandardiser FitDensityStandardiser(std::span<const int> labels,
                                           std::span<const double> density, int num_classes);

}  // namespace calib
