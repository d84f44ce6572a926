// The detections of one split as the extension holds them: the library's own
// Detections (validated once, never changed afterwards) and where they came from.
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "calib/detections.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/matching.hpp"
#include "calib/raw_boxes.hpp"

namespace calib::python {

struct DetectionsHandle {
  Detections d;
  // The file read (as given), or empty for detections built from arrays.
  std::string path;
  // The file's SHA-256, computed when it was read (so that a result never
  // names the bytes of a later version of the file); empty for arrays.
  std::string sha256;
  // What detection quality needs (a file written by calib match, or the
  // result of calib.match); nullopt otherwise.
  std::optional<DetectionTruth> truth;
  // The query features calib.match kept (written by save); nullopt otherwise.
  std::optional<QueryArray> query;
  // Read from raw predictions: the source's record as JSON text
  // (io::SourceRecord), which outputs carry beside path and sha256 (then the
  // source's digest); empty otherwise.
  std::string source;
  // How messages name these detections: the path, or "Detections".
  std::string Source() const { return path.empty() ? std::string("Detections") : path; }
};

// The source Python's readers name: `data` (named `data_arg` in messages)
// with its ground truth and query files where given (empty: none), each
// partner checked to exist (FileNotFoundError otherwise).
io::DetectionsSource PythonSource(const std::string& data, const std::string& data_arg,
                                  const std::string& ground_truth, const std::string& query);

void RegisterDetections(pybind11::module_& m);
void RegisterMatch(pybind11::module_& m);

}  // namespace calib::python
