// A simulated query-based 3D detector: detection caches with the
// miscalibration patterns the paper studies. The generative model is
// documented in docs/simulated-data.md.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "calib/detections.hpp"

namespace calib {

// The ten nuScenes detection classes, in the usual index order.
const std::vector<std::string>& NuScenesClassNames();

// A MultiCorrupt-style corruption: how strongly severity 3 lowers the query
// density, raises the residual scale and lowers precision beyond what the
// density explains. Severity k applies k/3 of each.
struct CorruptionProfile {
  std::string_view name;
  double density_drop;       // fraction of density lost at severity 3
  double residual_growth;    // fractional growth of the true residual scale
  double precision_drop;     // extra logit shift of the true match probability
};
const std::vector<CorruptionProfile>& Corruptions();

struct SimulationOptions {
  std::uint64_t seed = 1;
  // Frames of the validation split; nuScenes val has 6019.
  int samples = 6000;
  // Frames of each shifted split. Smaller than `samples` by default: 24
  // shifted splits at full size would take ~25x the disk of the validation one.
  int shift_samples = 1000;
  // Mean number of detection candidates per frame; those scoring below 0.01
  // are not cached (about 40 per frame remain above 0.05).
  double candidates_per_sample = 45.0;

  bool IsValid(std::string* error) const;
};

// One simulated split. `corruption` is an index into Corruptions() with
// severity 1..3, or -1 (and severity 0) for the in-distribution validation
// split. The same options and split give the same bits.
Detections SimulateSplit(const SimulationOptions& options, int corruption, int severity);

// An in-distribution split of `options.samples` frames like the validation
// split, on a random stream of its own: the detector's training data (its
// true positives' query features are what a density model is fitted on).
Detections SimulateTrainingSplit(const SimulationOptions& options);

}  // namespace calib
