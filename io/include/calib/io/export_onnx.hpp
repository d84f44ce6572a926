// `calib export --format onnx`: one fit of an artefact as a standard ONNX
// model (opset 13, standard operators only; DESIGN section 15), or grafted
// onto an existing model (a detector) whose tensors feed its inputs.
//
// The graph is the map's own definition: the exporter instantiates the maps
// of calib/definitions/maps.hpp on a symbolic value type whose arithmetic
// records ONNX nodes (docs/deployment.md, "ONNX").
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/io/export.hpp"

namespace calib::io {

// The floating-point type the graph computes in. Inputs and outputs are
// float32 either way. float32 is what TensorRT runs (it has no float64);
// float64 reproduces calib's double arithmetic before the outputs are
// rounded to float32 (onnxruntime runs it; TensorRT does not load it).
enum class OnnxPrecision { kFloat32, kFloat64 };

struct OnnxOptions {
  OnnxPrecision precision = OnnxPrecision::kFloat32;
};

// The names of the calibrator's inputs that fit `f` reads, in the order the
// model declares them: logit, label, density or z_dens (classification);
// var, label, ego_dist, density or z_dens (regression). label is read by a
// class-wise map and by a density-aware map on raw density (per-class
// statistics); var by every regression map (Depth ignores its values).
std::vector<std::string> OnnxInputNames(const Artefact& a, const ThresholdFit& f);

// The output's name: "score" (classification) or "var_calibrated".
std::string OnnxOutputName(const Artefact& a);

// A standalone model (ModelProto bytes) of fit `f`. Throws kInvalidData
// naming the artefact where its golden vectors overflow (ExportGoldenVectors).
std::string OnnxModelExport(const Artefact& a, const ThresholdFit& f, const ExportSource& source,
                            const OnnxOptions& options);

// One --connect INPUT=TENSOR: the calibrator's input fed from the model's tensor.
struct OnnxConnection {
  std::string input, tensor;
};

// `model` (the bytes of the ONNX file `model_path`) with the calibrator of
// fit `f` appended: every connection's tensor feeds that input, the model's
// nodes, initializers and outputs are kept and the calibrator's output
// added. Throws calib::Error naming the flag or the tensor: kUsage for a
// connection that names no calibrator input, misses one the fit reads,
// repeats one or names a tensor the model does not have; kInvalidData for a
// file that is not an ONNX model, an opset below 11, a tensor whose declared
// type or shape the input cannot take, or an output name already in use.
std::string OnnxAppendExport(std::string_view model, const std::string& model_path,
                             const std::vector<OnnxConnection>& connections, const Artefact& a,
                             const ThresholdFit& f, const ExportSource& source,
                             const OnnxOptions& options);

}  // namespace calib::io
