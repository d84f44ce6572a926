// An ONNX graph under construction: nodes, constant tensors (initializers),
// inputs and outputs, and their encoding as ONNX's GraphProto and ModelProto
// (onnx/onnx.proto, IR version 7). Names of the tensors it makes start with
// a prefix, so that a graph grafted onto another model cannot collide with
// the model's own names.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "protobuf_wire.hpp"

namespace calib::io::onnx {

// TensorProto.DataType values.
enum class ElemType : int { kFloat = 1, kInt32 = 6, kInt64 = 7, kBool = 9, kDouble = 11 };
const char* ElemTypeName(int type);

// One dimension of a declared shape: a size, or a symbolic name ("N").
struct Dim {
  std::int64_t size = -1;  // >= 0 where known
  std::string symbol;
};
struct TensorType {
  int elem_type = 0;             // 0: not declared
  bool has_shape = false;        // a shape (possibly of rank 0) is declared
  std::vector<Dim> shape;
};
std::string ShapeText(const TensorType& t);  // "[N,7] float32", "[?] int64"

struct ValueInfo {
  std::string name;
  TensorType type;
};

struct Attribute {
  std::string name;
  std::int64_t value = 0;  // INT attributes only (Cast's `to`, Gather's `axis`)
};

struct Node {
  std::string op;
  std::vector<std::string> inputs, outputs;
  std::vector<Attribute> attributes;
  std::string name;
};

struct Initializer {
  std::string name;
  ElemType type = ElemType::kFloat;
  std::vector<std::int64_t> dims;
  std::string raw;  // little-endian values
};

class Graph {
 public:
  Graph(std::string prefix, ElemType compute) : prefix_(std::move(prefix)), compute_(compute) {}

  // The floating-point type the calibrator computes in.
  ElemType compute() const { return compute_; }

  // A node with one output; returns the output's name.
  std::string Op(std::string_view op, std::vector<std::string> inputs,
                 std::vector<Attribute> attributes = {});
  // A node writing the given output name (graph outputs).
  void OpNamed(std::string_view op, std::vector<std::string> inputs, std::string output,
               std::vector<Attribute> attributes = {});

  // Constant tensors, one initializer per distinct content.
  std::string Reals(const std::vector<double>& values, std::vector<std::int64_t> dims);  // compute type
  std::string Real(double value) { return Reals({value}, {}); }
  std::string Int64s(const std::vector<std::int64_t>& values, std::vector<std::int64_t> dims);
  std::string Int64(std::int64_t value) { return Int64s({value}, {}); }

  void AddInput(ValueInfo v) { inputs_.push_back(std::move(v)); }
  void AddOutput(ValueInfo v) { outputs_.push_back(std::move(v)); }

  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<Initializer>& initializers() const { return initializers_; }
  const std::vector<ValueInfo>& inputs() const { return inputs_; }
  const std::vector<ValueInfo>& outputs() const { return outputs_; }

  // GraphProto fields of the nodes, initializers, inputs and outputs; the
  // fields a merge into another GraphProto appends.
  protobuf::Writer EncodeContents() const;

 private:
  std::string Constant(ElemType type, std::string raw, std::vector<std::int64_t> dims);

  std::string prefix_;
  ElemType compute_;
  std::vector<Node> nodes_;
  std::vector<Initializer> initializers_;
  std::map<std::string, std::string> constant_names_;  // content key -> name
  std::vector<ValueInfo> inputs_, outputs_;
  int counter_ = 0;
};

protobuf::Writer EncodeValueInfo(const ValueInfo& v);

// ModelProto field numbers and the opset domain's version.
inline constexpr int kModelIrVersion = 1, kModelProducerName = 2, kModelProducerVersion = 3,
                     kModelDocString = 6, kModelGraph = 7, kModelOpsetImport = 8,
                     kModelMetadata = 14;
inline constexpr int kGraphNode = 1, kGraphName = 2, kGraphInitializer = 5, kGraphDocString = 10,
                     kGraphInput = 11, kGraphOutput = 12, kGraphValueInfo = 13;

protobuf::Writer EncodeOpset(std::int64_t version);
protobuf::Writer EncodeMetadata(const std::string& key, const std::string& value);

}  // namespace calib::io::onnx
