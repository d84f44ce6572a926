// The nuScenes JSON forms (DESIGN section 11): a detector's results file
// ({"meta": ..., "results": {sample_token: [box, ...]}}), as every nuScenes
// detector writes it, and ground truth in the devkit's serialised EvalBoxes
// form ({sample_token: [box, ...]} with ego_translation and num_pts). Read
// with simdjson's On-Demand API.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "calib/io/predictions_file.hpp"
#include "calib/raw_boxes.hpp"

namespace calib::io {

struct NuScenesJsonOptions {
  // The HDF5 file whose /query [M, D] dataset the boxes' `query_index` keys
  // index; empty when the boxes carry none.
  std::filesystem::path query_file;
  RawReadOptions hdf5;  // for query_file
};

// Reads both files into RawDetections: class_names are calib's nuScenes
// order (NuScenesClassNames), attribute_names the devkit's eight, samples
// the results' tokens in their order. Per box: `translation`, `size`
// (w, l, h), `rotation` (w, x, y, z), `velocity` (numbers, or null / NaN
// where unknown), `detection_name`, `attribute_name` ("" for none), and for
// predictions `detection_score`; optional `ego_translation`, and the
// probabilistic extension keys `logit`, `var` (7 numbers, DESIGN section 3's
// order), `density`, `z_dens`, `query_index`. Unknown keys are ignored, as
// the devkit ignores them. A prediction without ego_translation takes its
// sample's ego position from the ground truth (translation -
// ego_translation of the sample's first box).
//
// Every rule is checked; a rejection is an Error with kInvalidData naming
// the file, the sample token, the box index, the field and the rule: JSON
// that is truncated, not UTF-8 or not JSON, numbers out of range, unknown
// class or attribute names, NaN or infinite box values, non-positive sizes,
// a zero-norm quaternion, a token repeated, predictions and ground truth
// over different samples, more than 500 predictions in a sample, a
// query_index past its dataset.
RawDetections ReadNuScenesJson(const std::filesystem::path& results, const std::filesystem::path& ground_truth,
                               const NuScenesJsonOptions& options = {});

// The parse of one document held in memory, for the fuzzer: `text` as the
// results form (`ground_truth` false) or the ground-truth form; what a box
// names goes to `out`'s predictions or ground truth, sample tokens to
// `out.sample_tokens`. Throws what ReadNuScenesJson throws.
void ParseNuScenesJson(std::string_view text, const std::string& name, bool ground_truth, RawDetections& out);

// Writes `raw` in the two forms (the results with ego_translation per box,
// so that no pose need be derived), atomically. Yaw becomes the quaternion
// (cos(yaw/2), 0, 0, sin(yaw/2)), its z component nudged by ulps until it
// reads back to the same yaw; numbers are written in the shortest form that
// reads back to the same double. So the two forms of the same boxes read
// into the same doubles.
void WriteNuScenesJson(const std::filesystem::path& results, const std::filesystem::path& ground_truth,
                       const RawDetections& raw);

// Whether `path` starts like a JSON document ('{' after white space), for
// commands that take either form.
bool LooksLikeJson(const std::filesystem::path& path);

}  // namespace calib::io
