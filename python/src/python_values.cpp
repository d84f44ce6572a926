#include "python_values.hpp"

#include "calib/detections.hpp"
#include "calib/error.hpp"

namespace py = pybind11;

namespace calib::python {

std::string Shown(py::handle value) { return Quoted(py::repr(value).cast<std::string>()); }

std::string TypeName(py::handle value) { return Py_TYPE(value.ptr())->tp_name; }

std::string Utf8Text(py::handle value, const std::string& what) {
  if (!PyUnicode_Check(value.ptr())) ThrowUsage(what + ": expected a str, got " + TypeName(value) + " " + Shown(value));
  Py_ssize_t size = 0;
  const char* bytes = PyUnicode_AsUTF8AndSize(value.ptr(), &size);
  if (bytes == nullptr) {
    PyErr_Clear();
    ThrowUsage(what + ": " + Shown(value) +
               " is not valid UTF-8 text (it holds a lone surrogate, as a file name that is not UTF-8 "
               "decodes to); give UTF-8 text");
  }
  return std::string(bytes, static_cast<size_t>(size));
}

std::vector<std::string> ClassNamesOf(py::handle value, const std::string& what) {
  if (!PyList_Check(value.ptr()) && !PyTuple_Check(value.ptr()))
    ThrowUsage(what + ": expected a list of str, one name per class index; got " + TypeName(value) + " " +
               Shown(value));
  std::vector<std::string> names;
  size_t k = 0;
  for (py::handle item : value) names.push_back(Utf8Text(item, what + "[" + std::to_string(k++) + "]"));
  if (const auto v = FindClassNamesViolation(names)) ThrowUsage(what + " " + v->rule);
  return names;
}

std::optional<std::int64_t> OptionalInteger(py::handle value, const std::string& what) {
  if (value.is_none()) return std::nullopt;
  const py::module_ np = py::module_::import("numpy");
  const bool integer = (PyLong_Check(value.ptr()) || py::isinstance(value, np.attr("integer"))) &&
                       !PyBool_Check(value.ptr());
  if (!integer) ThrowUsage(what + ": expected an int, got " + TypeName(value) + " " + Shown(value));
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(py::int_(py::reinterpret_borrow<py::object>(value)).ptr(), &overflow);
  if (overflow != 0) ThrowUsage(what + ": " + Shown(value) + " is outside the signed 64-bit integers");
  return static_cast<std::int64_t>(v);
}

}  // namespace calib::python
