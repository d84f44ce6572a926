// What the standalone and the grafted ONNX exports share: the declared types
// of the calibrator's inputs and output, the model's metadata and the
// compute type of the options (io/src/export_onnx.cpp).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "calib/io/export_onnx.hpp"
#include "onnx_graph.hpp"

namespace calib::io::onnx {

inline constexpr std::int64_t kIrVersion = 7;     // ONNX 1.8's, the first with opset 13
inline constexpr std::int64_t kOpsetVersion = 13;  // DESIGN section 15

// [N] float32 (label: [N] int64; var, var_calibrated: [N,7] float32).
TensorType DeclaredTypeOf(const std::string& input);

// metadata_props of the model: calib's version, the fit (task, method, scope,
// threshold, gamma, density input, class names, inputs), the precision and
// the artefact's SHA-256, so that a deployed graph tells which fit it runs.
// Keys start with `key_prefix` ("calib." standalone; "calib.score." and
// "calib.var_calibrated." grafted, so that one model can carry both).
std::vector<std::pair<std::string, std::string>> ModelMetadata(const Artefact& a, const ThresholdFit& f,
                                                               const ExportSource& source,
                                                               const OnnxOptions& options,
                                                               const std::string& key_prefix);

// A paragraph on the inputs and the output, for the graph's doc_string.
std::string GraphDocString(const Artefact& a, const ThresholdFit& f, const ExportSource& source);

ElemType ComputeType(const OnnxOptions& options);

}  // namespace calib::io::onnx
