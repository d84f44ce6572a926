// The calibrator grafted onto an existing ONNX model (calib export --format
// onnx --append-to MODEL --connect INPUT=TENSOR ...).
#include <algorithm>

#include "calib/error.hpp"
#include "calib/io/export_onnx.hpp"
#include "onnx_calibrator.hpp"
#include "onnx_export_common.hpp"
#include "onnx_model_reader.hpp"

namespace calib::io {
namespace {

using onnx::Dim;
using onnx::ElemType;
using onnx::TensorType;

constexpr std::int64_t kMinimumOpset = 11;  // the operators used are unchanged from 11 on

std::string Joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string Flag(const OnnxConnection& c) { return "--connect " + c.input + "=" + c.tensor; }

// Every calibrator input connected once, nothing else; each tensor present.
void CheckConnections(const std::vector<OnnxConnection>& connections, const std::vector<std::string>& inputs,
                      const onnx::ModelView& m, const std::string& path, const Artefact& a) {
  const std::vector<std::string> known = {"logit", "label", "density", "z_dens", "var", "ego_dist"};
  std::set<std::string> seen;
  for (const OnnxConnection& c : connections) {
    if (std::find(known.begin(), known.end(), c.input) == known.end())
      ThrowUsage(Flag(c) + ": '" + c.input + "' is not a calibrator input; this " +
                 std::string(a.MethodName()) + " " + std::string(ScopeName(a.scope)) + " fit reads " +
                 Joined(inputs));
    if (std::find(inputs.begin(), inputs.end(), c.input) == inputs.end())
      ThrowUsage(Flag(c) + ": this " + std::string(a.MethodName()) + " " + std::string(ScopeName(a.scope)) +
                 " fit does not read " + c.input + "; it reads " + Joined(inputs));
    if (!seen.insert(c.input).second) ThrowUsage(Flag(c) + ": " + c.input + " is connected twice");
    if (!m.names.count(c.tensor)) {
      std::string outputs = Joined(m.outputs);
      ThrowUsage(Flag(c) + ": " + path + " has no tensor named '" + c.tensor + "'" +
                 (outputs.empty() ? std::string() : "; its outputs are " + outputs));
    }
  }
  for (const std::string& input : inputs)
    if (!seen.count(input))
      ThrowUsage("--connect: this " + std::string(a.MethodName()) + " " + std::string(ScopeName(a.scope)) +
                 " fit reads " + Joined(inputs) + "; give " + input + "=TENSOR too");
}

// The tensor's element type as the calibrator takes it; throws where the
// declared type or shape cannot be the input's.
ElemType CheckDeclared(const OnnxConnection& c, const onnx::ModelView& m, const std::string& path,
                       std::int64_t& rows) {
  const TensorType want = onnx::DeclaredTypeOf(c.input);
  const auto found = m.declared.find(c.tensor);
  const ElemType wanted_type = static_cast<ElemType>(want.elem_type);
  if (found == m.declared.end()) return wanted_type;  // not declared: onnxruntime checks at load
  const TensorType& have = found->second;
  auto refuse = [&](const std::string& why) {
    ThrowInvalidData(Flag(c) + ": " + path + " declares '" + c.tensor + "' as " + onnx::ShapeText(have) +
                     "; the calibrator's " + c.input + " is " + onnx::ShapeText(want) + " (" + why + ")");
  };
  ElemType type = wanted_type;
  if (have.elem_type != 0) {
    const bool label_int32 = c.input == "label" && have.elem_type == static_cast<int>(ElemType::kInt32);
    if (have.elem_type != want.elem_type && !label_int32) refuse("another element type");
    if (label_int32) type = ElemType::kInt32;
  }
  if (have.has_shape) {
    if (have.shape.size() != want.shape.size()) refuse("another rank");
    if (want.shape.size() == 2 && have.shape[1].size >= 0 && have.shape[1].size != kNumOutputs)
      refuse("var needs 7 columns");
    const Dim& n = have.shape[0];
    if (n.size >= 0) {
      if (rows >= 0 && rows != n.size) refuse("another number of rows than the other inputs");
      rows = n.size;
    }
  }
  return type;
}

// A prefix no top-level name of the model starts with.
std::string FreePrefix(const onnx::ModelView& m) {
  for (int k = 1;; ++k) {
    const std::string prefix = k == 1 ? "calib/" : "calib_" + std::to_string(k) + "/";
    const bool used = std::any_of(m.names.begin(), m.names.end(),
                                  [&](const std::string& n) { return n.rfind(prefix, 0) == 0; });
    if (!used) return prefix;
  }
}

}  // namespace

std::string OnnxAppendExport(std::string_view model, const std::string& model_path,
                             const std::vector<OnnxConnection>& connections, const Artefact& a,
                             const ThresholdFit& f, const ExportSource& source, const OnnxOptions& options) {
  (void)ExportGoldenVectors(a, f, source);
  const onnx::ModelView m = onnx::ReadModel(model, model_path);
  if (m.ir_version < 4)
    ThrowInvalidData(model_path + ": IR version " + std::to_string(m.ir_version) +
                     " (ONNX before 1.3); export the model again with a current exporter");
  if (m.opset < kMinimumOpset)
    ThrowInvalidData(model_path + ": " +
                     (m.opset == 0 ? std::string("imports no ai.onnx opset")
                                   : "opset " + std::to_string(m.opset)) +
                     "; the calibrator needs opset 11 or later: export the model again with opset >= 11");
  const std::vector<std::string> inputs = OnnxInputNames(a, f);
  CheckConnections(connections, inputs, m, model_path, a);
  const std::string output = OnnxOutputName(a);
  if (m.names.count(output))
    ThrowInvalidData(model_path + " already has a tensor named '" + output +
                     "', the calibrator's output; rename it in the model");

  std::map<std::string, onnx::Feed> feeds;
  std::int64_t rows = -1;
  for (const OnnxConnection& c : connections) feeds[c.input] = {c.tensor, CheckDeclared(c, m, model_path, rows)};
  onnx::Graph g(FreePrefix(m), onnx::ComputeType(options));
  onnx::AppendCalibrator(a, f, feeds, output, g);
  g.AddOutput({output, onnx::DeclaredTypeOf(output)});

  // The model's fields as they were, its graph with the calibrator's nodes,
  // initializers and output appended (a repeated field grows by appending),
  // and calib's metadata added.
  protobuf::Writer graph;
  graph.Raw(m.graph);
  graph.Raw(g.EncodeContents().bytes());
  protobuf::Writer out;
  for (const protobuf::Field& field : m.fields) {
    if (field.number == onnx::kModelGraph) out.Message(onnx::kModelGraph, graph);
    else out.Raw(field.encoded);
  }
  for (const auto& [key, value] : onnx::ModelMetadata(a, f, source, options, "calib." + output + "."))
    out.Message(onnx::kModelMetadata, onnx::EncodeMetadata(key, value));
  return out.bytes();
}

}  // namespace calib::io
