#include "json_convert.hpp"

#include <cmath>

namespace py = pybind11;

namespace calib::python {

py::object JsonToPython(const nlohmann::json& j) {
  using T = nlohmann::json::value_t;
  switch (j.type()) {
    case T::null:
    case T::discarded:
      return py::none();
    case T::boolean:
      return py::bool_(j.get<bool>());
    case T::number_integer:
      return py::int_(j.get<std::int64_t>());
    case T::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case T::number_float: {
      const double v = j.get<double>();
      if (!std::isfinite(v)) return py::none();
      return py::float_(v);
    }
    case T::string:
      return py::str(j.get_ref<const std::string&>());
    case T::array: {
      py::list out(j.size());
      for (size_t k = 0; k < j.size(); ++k) out[k] = JsonToPython(j[k]);
      return out;
    }
    case T::object: {
      py::dict out;
      for (const auto& [key, value] : j.items()) out[py::str(key)] = JsonToPython(value);
      return out;
    }
    case T::binary:
      break;
  }
  throw py::value_error("JSON value of a type Python cannot hold (binary)");
}

nlohmann::json PythonToJson(py::handle o, const std::string& where) {
  if (o.is_none()) return nullptr;
  // bool before int: Python's bool is an int.
  if (py::isinstance<py::bool_>(o)) return o.cast<bool>();
  if (py::isinstance<py::int_>(o)) {
    if (o.attr("__lt__")(0).cast<bool>()) return o.cast<std::int64_t>();
    return o.cast<std::uint64_t>();
  }
  if (py::isinstance<py::float_>(o)) {
    const double v = o.cast<double>();
    if (!std::isfinite(v)) throw py::value_error(where + ": a non-finite number cannot be stored in JSON");
    return v;
  }
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (py::isinstance<py::dict>(o)) {
    nlohmann::json out = nlohmann::json::object();
    for (auto [key, value] : o.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key)) {
        throw py::value_error(where + ": member names must be strings, got " +
                              py::repr(key).cast<std::string>());
      }
      const std::string name = key.cast<std::string>();
      out[name] = PythonToJson(value, where + "." + name);
    }
    return out;
  }
  if (py::isinstance<py::list>(o) || py::isinstance<py::tuple>(o)) {
    nlohmann::json out = nlohmann::json::array();
    size_t k = 0;
    for (auto item : o) out.push_back(PythonToJson(item, where + "[" + std::to_string(k++) + "]"));
    return out;
  }
  throw py::value_error(where + ": " + py::repr(o.get_type()).cast<std::string>() +
                        " cannot be stored in JSON; use dict, list, str, int, float, bool or None");
}

}  // namespace calib::python
