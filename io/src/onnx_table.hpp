// Isotonic knots and histogram bins as ONNX tensors: the graph's overloads
// of maps.hpp's TableInterpolate and TableBin (found by argument-dependent
// lookup when CalibratedConfidence is instantiated on onnx::Value), with the
// semantics of scalar.hpp's Interpolate and BinValue.
//
// Each parameter set's row (x padded with +inf, so that it stays sorted) has
// K entries, K a power of two above every row's count; the number of x <= v
// is found by a binary search of log2(K) Gather/compare/Where steps, which
// is std::upper_bound's answer. Standard operators only.
#pragma once

#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "onnx_value.hpp"

namespace calib::io::onnx {

struct GraphTable {
  Graph* graph = nullptr;
  std::string x, y;             // flat [sets * K] tables of the compute type
  std::int64_t row_length = 0;  // K
  std::string row_start;        // int64 per row, set * K; or the scalar 0
  Value x_first, x_last, y_first, y_last;  // isotonic: each row's end knots
};

// The tables of `sets` (all of one isotonic or histogram method); `label`
// (int64 [N], valid) picks the set of each row, or is empty for one set.
GraphTable MakeGraphTable(Graph& g, const std::vector<const ClassificationCalibrator*>& sets,
                          const std::string& label);

// Interpolate(x, y, n, v) of each row's set.
Value TableInterpolate(const GraphTable& t, const Value& v);
// BinValue(edges, n, values, p) of each row's set.
Value TableBin(const GraphTable& t, const Value& p);

}  // namespace calib::io::onnx
