#include "onnx_model_reader.hpp"

#include "calib/error.hpp"

namespace calib::io::onnx {
namespace {

using protobuf::Field;
using protobuf::ReadFields;
using protobuf::WireType;

// Field numbers of onnx.proto read here.
constexpr int kValueInfoName = 1, kValueInfoType = 2, kTypeTensor = 1, kTensorElemType = 1,
              kTensorShape = 2, kShapeDim = 1, kDimValue = 1, kDimParam = 2;
constexpr int kNodeOutput = 2;
constexpr int kInitializerDims = 1, kInitializerDataType = 2, kInitializerName = 8;
constexpr int kOpsetDomain = 1, kOpsetVersion = 2;

bool IsBytes(const Field& f) { return f.type == WireType::kBytes; }

TensorType ReadTensorType(std::string_view type_proto, const std::string& what) {
  TensorType t;
  for (const Field& f : ReadFields(type_proto, what)) {
    if (f.number != kTypeTensor || !IsBytes(f)) continue;  // sequences, maps: not a tensor
    for (const Field& g : ReadFields(f.payload, what)) {
      if (g.number == kTensorElemType && g.type == WireType::kVarint) t.elem_type = static_cast<int>(g.value);
      if (g.number != kTensorShape || !IsBytes(g)) continue;
      t.has_shape = true;
      for (const Field& d : ReadFields(g.payload, what)) {
        if (d.number != kShapeDim || !IsBytes(d)) continue;
        Dim dim;
        for (const Field& v : ReadFields(d.payload, what)) {
          if (v.number == kDimValue && v.type == WireType::kVarint) dim.size = static_cast<std::int64_t>(v.value);
          if (v.number == kDimParam && IsBytes(v)) dim.symbol = std::string(v.payload);
        }
        t.shape.push_back(dim);
      }
    }
  }
  return t;
}

void ReadValueInfo(std::string_view message, const std::string& what, ModelView& m, bool output) {
  std::string name;
  TensorType type;
  for (const Field& f : ReadFields(message, what)) {
    if (f.number == kValueInfoName && IsBytes(f)) name = std::string(f.payload);
    if (f.number == kValueInfoType && IsBytes(f)) type = ReadTensorType(f.payload, what);
  }
  if (name.empty()) return;
  m.names.insert(name);
  if (type.elem_type != 0 || type.has_shape) m.declared[name] = type;
  if (output) m.outputs.push_back(name);
}

void ReadInitializer(std::string_view message, const std::string& what, ModelView& m) {
  std::string name;
  TensorType type;
  type.has_shape = true;
  for (const Field& f : ReadFields(message, what)) {
    if (f.number == kInitializerName && IsBytes(f)) name = std::string(f.payload);
    if (f.number == kInitializerDataType && f.type == WireType::kVarint) type.elem_type = static_cast<int>(f.value);
    if (f.number == kInitializerDims)
      for (std::uint64_t d : protobuf::ReadPackedVarints(f, what))
        type.shape.push_back(Dim{static_cast<std::int64_t>(d), ""});
  }
  if (name.empty()) return;
  m.names.insert(name);
  m.declared.emplace(name, type);  // a graph input's declaration, read first, wins
}

void ReadGraph(ModelView& m, const std::string& what) {
  for (const Field& f : ReadFields(m.graph, what)) {
    if (!IsBytes(f)) continue;
    switch (f.number) {
      case kGraphNode:
        for (const Field& g : ReadFields(f.payload, what))
          if (g.number == kNodeOutput && IsBytes(g) && !g.payload.empty()) m.names.insert(std::string(g.payload));
        break;
      case kGraphInput: ReadValueInfo(f.payload, what, m, false); break;
      case kGraphOutput: ReadValueInfo(f.payload, what, m, true); break;
      case kGraphValueInfo: ReadValueInfo(f.payload, what, m, false); break;
      default: break;
    }
  }
  // Initializers after the declarations, which take precedence.
  for (const Field& f : ReadFields(m.graph, what))
    if (IsBytes(f) && f.number == kGraphInitializer) ReadInitializer(f.payload, what, m);
}

}  // namespace

ModelView ReadModel(std::string_view bytes, const std::string& path) {
  ModelView m;
  m.fields = ReadFields(bytes, path);
  bool has_graph = false;
  for (const Field& f : m.fields) {
    if (f.number == kModelIrVersion && f.type == WireType::kVarint) m.ir_version = static_cast<std::int64_t>(f.value);
    if (f.number == kModelGraph && IsBytes(f)) {
      if (has_graph) ThrowInvalidData(path + ": the model has two graph fields; write it with one");
      m.graph = f.payload;
      has_graph = true;
    }
    if (f.number == kModelOpsetImport && IsBytes(f)) {
      std::string domain;
      std::int64_t version = 0;
      for (const Field& g : ReadFields(f.payload, path)) {
        if (g.number == kOpsetDomain && IsBytes(g)) domain = std::string(g.payload);
        if (g.number == kOpsetVersion && g.type == WireType::kVarint) version = static_cast<std::int64_t>(g.value);
      }
      if (domain.empty() || domain == "ai.onnx") m.opset = version;
    }
  }
  if (!has_graph || m.ir_version == 0)
    ThrowInvalidData(path + ": not an ONNX model (no ir_version or no graph); give the detector's .onnx file");
  ReadGraph(m, path);
  return m;
}

}  // namespace calib::io::onnx
