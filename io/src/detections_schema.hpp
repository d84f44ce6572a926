// The detections reader's refusal of a file of another schema, which
// LoadDetections recognises to read that file as its schema says instead
// (a lone HDF5 --data is read as a detections file first: docs/choices.md,
// "No sniff before a detections file").
#pragma once

#include <string>

#include "calib/error.hpp"

namespace calib::io::detail {

// The rule the reader states for a root attribute `schema` of this value.
std::string OtherSchemaRule(const std::string& schema);

// Whether `e` is the reader's refusal of the file `name` for a root
// attribute `schema` of this value.
bool IsOtherSchemaRefusal(const Error& e, const std::string& name, const std::string& schema);

}  // namespace calib::io::detail
