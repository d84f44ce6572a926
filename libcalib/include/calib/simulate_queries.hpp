// Query features of the simulated detector (`calib synth --query-dim D`):
// the decoder queries a density model is fitted on and scores. Each class's
// features lie near a curved two-dimensional manifold in D dimensions (one
// Gaussian fits it only roughly); a detection of lower query density lies
// farther from it, so corruption, which lowers the density, moves the
// features away from the training manifold. The generative model is in
// docs/simulated-data.md ("Query features").
#pragma once

#include <cstdint>
#include <vector>

#include "calib/detections.hpp"
#include "calib/raw_boxes.hpp"
#include "calib/simulate.hpp"

namespace calib {

// The feature dimensions synth accepts: 32 by default, 256 as the paper's
// decoder has, any in between or beyond up to kMaxQueryDim.
inline constexpr int kDefaultQueryDim = 32;
inline constexpr int kMaxQueryDim = 4096;

// The [N, dim] features of detections of classes `label` (0..9) and query
// densities `density` (in [0, 1]), drawn from random stream `stream` of
// `seed`. The same arguments give the same bits.
QueryArray SimulateQueries(const Eigen::ArrayXi& label, const Eigen::ArrayXd& density, int dim,
                           std::uint64_t seed, std::uint64_t stream);

// The training split's true positives and their features: what `calib
// density fit` is fitted on. The training split is an in-distribution split
// of `options.samples` frames on a stream of its own (not the validation
// split's detections).
struct TrainingQueries {
  QueryArray query;
  std::vector<int> label;
};
TrainingQueries SimulateTrainingQueries(const SimulationOptions& options, int dim);

// The random stream of SimulateQueries for the cached split (corruption,
// severity) and for its raw predictions: apart from every other stream of
// the simulator.
std::uint64_t QueryStream(int corruption, int severity, bool raw);

}  // namespace calib
