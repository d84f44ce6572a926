// The outer objective of an isotonic map of a parametrised feature (DA-IR,
// DESIGN sections 6 and 7): for each candidate parameter vector, the clipped
// loss of the isotonic (PAVA) map fitted on the feature it gives. Not smooth;
// searched by DE or NLopt.
#pragma once

#include <memory>

#include "calib/objectives/confidence_objectives.hpp"

namespace calib {

// The objective of an isotonic method with parameters (num_params > 0);
// kUsage for any other method. Equal, up to the order of the additions, to
// the mean over the slice of ClippedConfidenceLoss(loss, m.Predict(u_i), y_i)
// with m = FitIsotonicOfFeature(method, slice, x), but without building m:
// one radix sort of the feature and one pass over it per evaluation. Safe to
// call concurrently (each thread keeps its own buffers). The slice must
// outlive the objective.
std::unique_ptr<Objective> MakeIsotonicFeatureObjective(ClsMethod method, ConfidenceLoss loss,
                                                        const ConfidenceSlice& slice);

}  // namespace calib
