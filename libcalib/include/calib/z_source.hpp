// The z sources of calib/definitions/z_sources.hpp on a Detections table:
// which source a fit takes from a file, the dataset it reads, the check
// that a file can be calibrated by a fit of that source, and z of a row.
#pragma once

#include <string>

#include "calib/detections.hpp"

namespace calib {

// The source a fit of `d` takes z from (maps::ZSourceOfFile).
ZSource ZSourceOf(const Detections& d);

// The dataset of `d` that `source` computes z from, or nullptr where `d`
// has none; and that member itself, to fill.
const Eigen::ArrayXd* ZSourceValues(const Detections& d, ZSource source);
std::optional<Eigen::ArrayXd>& ZSourceDataset(Detections& d, ZSource source);

// Refuses (invalid data, naming `source_name`) detections that a
// density-aware fit of artefact `a` cannot calibrate: the source's dataset
// missing, or, for a scored density, a density not scored by the
// artefact's model (another model's, or one that names none), which would
// be standardised with statistics of another density.
void CheckZSourceInput(const Artefact& a, const ThresholdFit& f, const Detections& d,
                       const std::string& source_name);

// z of row i under fit f (0 where the method ignores the density); the
// file passed CheckZSourceInput.
double DensityDeviationOf(const Artefact& a, const ThresholdFit& f, const Detections& d, Eigen::Index i);

}  // namespace calib
