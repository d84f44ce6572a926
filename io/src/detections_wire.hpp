// A flat byte encoding of Detections, for the guarded child to hand what it
// read to the calib process (io/src/guarded_child.hpp): raw arrays, no HDF5.
#pragma once

#include <string>
#include <string_view>

#include "calib/detections.hpp"

namespace calib::io::detail {

// Writes the encoding of `d` to the file descriptor `fd` (straight from the
// arrays, no copy in between). Throws Error(kOther) when a write fails.
void WriteEncodedDetections(const Detections& d, int fd);

// The inverse of EncodeDetections. Bytes that are not such an encoding (a
// truncated report) give an Error with ErrorCode::kOther naming `name`.
Detections DecodeDetections(std::string_view bytes, const std::string& name);

}  // namespace calib::io::detail
