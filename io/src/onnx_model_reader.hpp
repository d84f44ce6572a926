// Reads what grafting onto an ONNX model needs from its ModelProto: the IR
// version, the default domain's opset, the graph's bytes, every tensor name
// of the main graph and the types and shapes it declares. Everything else
// stays bytes, carried over unchanged.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "onnx_graph.hpp"
#include "protobuf_wire.hpp"

namespace calib::io::onnx {

struct ModelView {
  std::int64_t ir_version = 0;
  std::int64_t opset = 0;  // of the default domain (ai.onnx); 0 where not imported
  std::string_view graph;  // the GraphProto's bytes
  std::vector<protobuf::Field> fields;  // ModelProto's fields in order
  std::set<std::string> names;          // inputs, outputs, initializers, node outputs, value_info
  std::map<std::string, TensorType> declared;  // types and shapes where declared
  std::vector<std::string> outputs;     // the graph's outputs in order
};

// `bytes` must outlive the view. Throws kInvalidData naming `path` where the
// bytes are not an ONNX model with a graph.
ModelView ReadModel(std::string_view bytes, const std::string& path);

}  // namespace calib::io::onnx
