// A simulated detector's raw output and its ground truth (DESIGN section
// 11's inputs), for `calib synth --raw`: objects around a moving ego
// vehicle, detected with range- and corruption-dependent misses, noisy
// boxes, duplicates, wrong-class and spurious predictions, boxes beyond the
// class ranges and ground truth without points. The generative model is in
// docs/simulated-data.md ("Raw predictions").
#pragma once

#include "calib/raw_boxes.hpp"
#include "calib/simulate.hpp"

namespace calib {

// One split's raw predictions and ground truth: the validation split
// (corruption -1, severity 0) or a shifted one (an index into Corruptions(),
// severity 1..3), `options.samples` or `options.shift_samples` frames. Boxes
// are in a global frame; every box carries its offset from the ego vehicle.
// Seeded apart from SimulateSplit (its files are unchanged by this one); the
// same options and split give the same bits.
RawDetections SimulateRawSplit(const SimulationOptions& options, int corruption, int severity);

}  // namespace calib
