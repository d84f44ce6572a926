// nlohmann::json <-> Python objects (dict, list, str, int, float, bool, None).
#pragma once

#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>
#include <string>

namespace calib::python {

// The object json.loads would return for j.dump(): numbers keep their bits,
// and a non-finite double becomes None, as nlohmann writes it as null.
pybind11::object JsonToPython(const nlohmann::json& j);

// The inverse, for documents that came from JsonToPython or json.load.
// Throws ValueError (naming `where` and the member) for anything JSON cannot
// hold: non-string keys, non-finite floats, other Python types.
nlohmann::json PythonToJson(pybind11::handle o, const std::string& where);

}  // namespace calib::python
