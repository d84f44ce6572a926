#include "onnx_graph.hpp"

#include <cstring>

namespace calib::io::onnx {
namespace {

// Field numbers of onnx.proto's messages used below.
constexpr int kNodeInput = 1, kNodeOutput = 2, kNodeName = 3, kNodeOpType = 4, kNodeAttribute = 5;
constexpr int kAttrName = 1, kAttrInt = 3, kAttrType = 20, kAttrTypeInt = 2;
constexpr int kTensorDims = 1, kTensorDataType = 2, kTensorName = 8, kTensorRawData = 9;
constexpr int kValueInfoName = 1, kValueInfoType = 2;
constexpr int kTypeTensor = 1, kTensorElemType = 1, kTensorShape = 2;
constexpr int kShapeDim = 1, kDimValue = 1, kDimParam = 2;

template <typename T>
void AppendLittleEndian(std::string& out, T value) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86-64 and aarch64 are little-endian
  out.append(reinterpret_cast<const char*>(bytes), sizeof(T));
}

protobuf::Writer EncodeNode(const Node& n) {
  protobuf::Writer w;
  for (const auto& in : n.inputs) w.Bytes(kNodeInput, in);
  for (const auto& out : n.outputs) w.Bytes(kNodeOutput, out);
  w.Bytes(kNodeName, n.name);
  w.Bytes(kNodeOpType, n.op);
  for (const Attribute& a : n.attributes) {
    protobuf::Writer attr;
    attr.Bytes(kAttrName, a.name);
    attr.Int(kAttrInt, a.value);
    attr.Int(kAttrType, kAttrTypeInt);
    w.Message(kNodeAttribute, attr);
  }
  return w;
}

protobuf::Writer EncodeInitializer(const Initializer& t) {
  protobuf::Writer w;
  for (std::int64_t d : t.dims) w.Int(kTensorDims, d);
  w.Int(kTensorDataType, static_cast<int>(t.type));
  w.Bytes(kTensorName, t.name);
  w.Bytes(kTensorRawData, t.raw);
  return w;
}

}  // namespace

const char* ElemTypeName(int type) {
  switch (type) {
    case 1: return "float32";
    case 2: return "uint8";
    case 3: return "int8";
    case 5: return "int16";
    case 6: return "int32";
    case 7: return "int64";
    case 9: return "bool";
    case 10: return "float16";
    case 11: return "float64";
    case 16: return "bfloat16";
    case 0: return "(type not declared)";
    default: return "another type";
  }
}

std::string ShapeText(const TensorType& t) {
  std::string s;
  if (!t.has_shape) {
    s = "(shape not declared)";
  } else {
    s = "[";
    for (size_t k = 0; k < t.shape.size(); ++k) {
      if (k) s += ',';
      const Dim& d = t.shape[k];
      s += d.size >= 0 ? std::to_string(d.size) : (d.symbol.empty() ? "?" : d.symbol);
    }
    s += "]";
  }
  return s + " " + ElemTypeName(t.elem_type);
}

std::string Graph::Op(std::string_view op, std::vector<std::string> inputs,
                      std::vector<Attribute> attributes) {
  std::string output = prefix_ + std::string(op) + "_" + std::to_string(counter_);
  OpNamed(op, std::move(inputs), output, std::move(attributes));
  return output;
}

void Graph::OpNamed(std::string_view op, std::vector<std::string> inputs, std::string output,
                    std::vector<Attribute> attributes) {
  Node n;
  n.op = std::string(op);
  n.inputs = std::move(inputs);
  n.outputs = {std::move(output)};
  n.attributes = std::move(attributes);
  n.name = prefix_ + "node_" + std::to_string(counter_++);
  nodes_.push_back(std::move(n));
}

std::string Graph::Constant(ElemType type, std::string raw, std::vector<std::int64_t> dims) {
  std::string key = std::to_string(static_cast<int>(type)) + ":";
  for (std::int64_t d : dims) key += std::to_string(d) + ",";
  key += ":" + raw;
  const auto found = constant_names_.find(key);
  if (found != constant_names_.end()) return found->second;
  Initializer t;
  t.name = prefix_ + "const_" + std::to_string(initializers_.size());
  t.type = type;
  t.dims = std::move(dims);
  t.raw = std::move(raw);
  constant_names_.emplace(std::move(key), t.name);
  initializers_.push_back(t);
  return t.name;
}

std::string Graph::Reals(const std::vector<double>& values, std::vector<std::int64_t> dims) {
  std::string raw;
  for (double v : values) {
    if (compute_ == ElemType::kDouble) AppendLittleEndian(raw, v);
    else AppendLittleEndian(raw, static_cast<float>(v));
  }
  return Constant(compute_, std::move(raw), std::move(dims));
}

std::string Graph::Int64s(const std::vector<std::int64_t>& values, std::vector<std::int64_t> dims) {
  std::string raw;
  for (std::int64_t v : values) AppendLittleEndian(raw, v);
  return Constant(ElemType::kInt64, std::move(raw), std::move(dims));
}

protobuf::Writer EncodeValueInfo(const ValueInfo& v) {
  protobuf::Writer tensor;
  tensor.Int(kTensorElemType, v.type.elem_type);
  if (v.type.has_shape) {
    protobuf::Writer shape;
    for (const Dim& d : v.type.shape) {
      protobuf::Writer dim;
      if (d.size >= 0) dim.Int(kDimValue, d.size);
      else dim.Bytes(kDimParam, d.symbol);
      shape.Message(kShapeDim, dim);
    }
    tensor.Message(kTensorShape, shape);
  }
  protobuf::Writer type;
  type.Message(kTypeTensor, tensor);
  protobuf::Writer w;
  w.Bytes(kValueInfoName, v.name);
  w.Message(kValueInfoType, type);
  return w;
}

protobuf::Writer Graph::EncodeContents() const {
  protobuf::Writer w;
  for (const Node& n : nodes_) w.Message(kGraphNode, EncodeNode(n));
  for (const Initializer& t : initializers_) w.Message(kGraphInitializer, EncodeInitializer(t));
  for (const ValueInfo& v : inputs_) w.Message(kGraphInput, EncodeValueInfo(v));
  for (const ValueInfo& v : outputs_) w.Message(kGraphOutput, EncodeValueInfo(v));
  return w;
}

protobuf::Writer EncodeOpset(std::int64_t version) {
  protobuf::Writer w;
  w.Bytes(1, "");  // the default domain, ai.onnx
  w.Int(2, version);
  return w;
}

protobuf::Writer EncodeMetadata(const std::string& key, const std::string& value) {
  protobuf::Writer w;
  w.Bytes(1, key);
  w.Bytes(2, value);
  return w;
}

}  // namespace calib::io::onnx
