// The detections of one split as the extension holds them: the library's own
// Detections (validated once, never changed afterwards) and where they came from.
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "calib/detections.hpp"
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
  // How messages name these detections: the path, or "Detections".
  std::string Source() const { return path.empty() ? std::string("Detections") : path; }
};

void RegisterDetections(pybind11::module_& m);
void RegisterMatch(pybind11::module_& m);

}  // namespace calib::python
