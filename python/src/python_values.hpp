// Python values that are not numpy arrays, checked as calib checks a file's
// attributes: text that must be UTF-8, class names, an optional integer. A
// bad value is a usage Error (ValueError) naming `what`, never a TypeError
// from a failed conversion.
#pragma once

#include <pybind11/pybind11.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace calib::python {

// How a message shows a value: its repr, cut to 200 characters.
std::string Shown(pybind11::handle value);
// "str", "numpy.float64".
std::string TypeName(pybind11::handle value);

// A str that encodes as UTF-8 (not one holding lone surrogates).
std::string Utf8Text(pybind11::handle value, const std::string& what);

// A list or tuple of str, each UTF-8, checked by the reader's rules on
// class_names (FindClassNamesViolation): none empty, none twice.
std::vector<std::string> ClassNamesOf(pybind11::handle value, const std::string& what);

// None, or an int (numpy's integers too; not a bool, not a float) within int64.
std::optional<std::int64_t> OptionalInteger(pybind11::handle value, const std::string& what);

}  // namespace calib::python
