// The calibrator of one artefact fit as ONNX nodes in a Graph: its inputs
// fed from tensors of the graph (the standalone model's inputs, or a
// detector's outputs), its output written under a given name.
#pragma once

#include <map>
#include <string>

#include "calib/artefact.hpp"
#include "onnx_graph.hpp"

namespace calib::io::onnx {

// A tensor that feeds a calibrator input, with its element type (float32
// for the real inputs; int64 or int32 for label).
struct Feed {
  std::string tensor;
  ElemType type = ElemType::kFloat;
};

// Appends the calibrator of fit `f` to `g`: `feeds` holds one entry per name
// of OnnxInputNames(a, f); the output (score [N] or var_calibrated [N,7],
// float32) is written as tensor `output`. A row whose label is not one of
// the artefact's classes gets NaN, as the runtime gives.
void AppendCalibrator(const Artefact& a, const ThresholdFit& f, const std::map<std::string, Feed>& feeds,
                      const std::string& output, Graph& g);

}  // namespace calib::io::onnx
