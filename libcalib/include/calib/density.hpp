// Density standardisation of DESIGN section 4: z = (q' - mu_c) / sigma_c with
// the mean and standard deviation of `density` over the calibration
// detections of class c at the threshold. The statistics travel in the
// artefact (DensityStandardiser, calib/definitions/artefact_model.hpp) so
// that test and shifted splits use calibration statistics.
#pragma once

#include <span>

#include "calib/definitions/artefact_model.hpp"

namespace calib {

// Statistics from the calibration rows (labels and densities of equal
// length): the population standard deviation (divisor n). A pooled spread of
// zero (or no rows at all) gives sigma = 1 so that z stays finite.
DensityStandardiser FitDensityStandardiser(std::span<const int> labels,
                                           std::span<const double> density, int num_classes);

}  // namespace calib
