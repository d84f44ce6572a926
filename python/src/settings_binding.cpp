#include "settings_binding.hpp"

#include <pybind11/stl.h>

#include "calib/error.hpp"
#include "calib/fitters/setting_text.hpp"
#include "python_values.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

// What a Python value is, as far as a setting cares.
enum class ValueKind { kBool, kInteger, kReal, kText, kSequence, kMapping, kOther };

ValueKind KindOf(py::handle v) {
  const py::module_ np = py::module_::import("numpy");
  if (PyBool_Check(v.ptr()) || py::isinstance(v, np.attr("bool_"))) return ValueKind::kBool;
  if (PyUnicode_Check(v.ptr())) return ValueKind::kText;
  if (PyFloat_Check(v.ptr()) || py::isinstance(v, np.attr("floating"))) return ValueKind::kReal;
  if (PyLong_Check(v.ptr()) || py::isinstance(v, np.attr("integer"))) return ValueKind::kInteger;
  if (PyDict_Check(v.ptr())) return ValueKind::kMapping;
  if (PyList_Check(v.ptr()) || PyTuple_Check(v.ptr())) return ValueKind::kSequence;
  if (py::isinstance(v, np.attr("ndarray")) && v.attr("ndim").cast<int>() == 1) return ValueKind::kSequence;
  return ValueKind::kOther;
}

[[noreturn]] void RefuseType(const FitSetting& s, const std::string& expected, py::handle v) {
  ThrowUsage(SettingLabel(s, Spelling::kKeyword) + ": expected " + expected + ", got " + TypeName(v) + " " +
             Shown(v));
}

std::string Digits(py::handle v) { return py::str(py::int_(py::reinterpret_borrow<py::object>(v))).cast<std::string>(); }
double RealOf(py::handle v) { return PyFloat_AsDouble(v.ptr()); }
// Python's repr of the float: the text a user wrote, as the command line
// quotes the flag's text.
std::string RealText(py::handle v) { return py::repr(py::float_(RealOf(v))).cast<std::string>(); }
std::string BoolText(py::handle v) { return PyObject_IsTrue(v.ptr()) ? "True" : "False"; }

// A number inside a structured value (a grid, a mutation pair, bounds): an
// int's digits, a float's repr; anything else refused.
std::string NumberInText(const FitSetting& s, py::handle v) {
  const ValueKind k = KindOf(v);
  if (k == ValueKind::kInteger) return Digits(v);
  if (k == ValueKind::kReal) return RealText(v);
  RefuseType(s, "numbers (int or float)", v);
}

std::string JoinedNumbers(const FitSetting& s, py::handle sequence, const char* separator) {
  std::string out;
  bool first = true;
  for (py::handle item : py::reinterpret_borrow<py::iterable>(sequence)) {
    if (!first) out += separator;
    first = false;
    out += NumberInText(s, item);
  }
  return out;
}

// "name=lo:hi,..." from {name: (lo, hi)}.
std::string BoundsText(const FitSetting& s, py::handle mapping) {
  std::string out;
  for (auto [key, range] : py::reinterpret_borrow<py::dict>(mapping)) {
    if (!PyUnicode_Check(key.ptr())) RefuseType(s, "parameter names (str) as keys", key);
    if (KindOf(range) != ValueKind::kSequence || py::len(range) != 2)
      RefuseType(s, "a (lo, hi) pair for each parameter", range);
    const auto pair = py::reinterpret_borrow<py::sequence>(range);
    out += (out.empty() ? "" : ",") + Utf8Text(key, SettingLabel(s, Spelling::kKeyword) + " name") + "=" +
           NumberInText(s, pair[0]) + ":" + NumberInText(s, pair[1]);
  }
  return out;
}

SettingInput NumberInput(const FitSetting& s, py::handle v, ValueKind k) {
  const bool integer = s.kind != SettingKind::kReal;
  switch (k) {
    case ValueKind::kInteger: return SettingInput::Integer(Digits(v));
    case ValueKind::kReal:
      return integer ? SettingInput::Text(RealText(v)) : SettingInput::Real(RealOf(v), RealText(v));
    // The command line's refusal of the word: "'True' must be an integer in ...".
    case ValueKind::kBool: return SettingInput::Text(BoolText(v));
    default: RefuseType(s, integer ? "an integer" : "a number (int or float)", v);
  }
}

SettingInput TextInput(const FitSetting& s, py::handle v, ValueKind k) {
  if (k == ValueKind::kText) return SettingInput::Text(Utf8Text(v, SettingLabel(s, Spelling::kKeyword)));
  const bool number = k == ValueKind::kInteger || k == ValueKind::kReal;
  if (s.name == "thresholds") {
    if (number) return SettingInput::Text(NumberInText(s, v));
    if (k == ValueKind::kSequence) return SettingInput::Text(JoinedNumbers(s, v, ","));
    RefuseType(s, "GRID text, a number or a sequence of numbers", v);
  }
  if (s.name == "de-mutation") {
    if (number) return SettingInput::Text(NumberInText(s, v));
    if (k == ValueKind::kSequence && py::len(v) == 2) return SettingInput::Text(JoinedNumbers(s, v, ","));
    RefuseType(s, "F, a (lo, hi) pair or its text", v);
  }
  if (s.name == "bounds") {
    if (k == ValueKind::kMapping) return SettingInput::Text(BoundsText(s, v));
    RefuseType(s, "text such as T=0.1:10 or a dict {name: (lo, hi)}", v);
  }
  RefuseType(s, "text", v);
}

}  // namespace

SettingInput SettingInputOf(const FitSetting& setting, py::handle value) {
  const ValueKind k = KindOf(value);
  switch (setting.kind) {
    case SettingKind::kInteger:
    case SettingKind::kSeed:
    case SettingKind::kReal: return NumberInput(setting, value, k);
    case SettingKind::kChoice:
      if (k != ValueKind::kText) RefuseType(setting, "text", value);
      return SettingInput::Text(Utf8Text(value, SettingLabel(setting, Spelling::kKeyword)));
    case SettingKind::kText: return TextInput(setting, value, k);
  }
  RefuseType(setting, "a value", value);
}

FitSettingInputs SettingInputsOf(const py::dict& kwargs) {
  FitSettingInputs inputs;
  for (auto [key, value] : kwargs) {
    if (value.is_none()) continue;
    const std::string name = key.cast<std::string>();
    const FitSetting* s = FindFitSetting(name);
    if (s == nullptr || name.find('-') != std::string::npos) {
      std::string names;
      for (const FitSetting& t : FitSettingTable()) names += (names.empty() ? "" : ", ") + SettingLabel(t, Spelling::kKeyword);
      ThrowUsage("'" + Quoted(name) + "' is not a fit setting; the settings are " + names);
    }
    inputs.Give(s->name, SettingInputOf(*s, value));
  }
  return inputs;
}

void RegisterSettings(py::module_& m) {
  m.def("fit_settings", [] {
    py::list out;
    for (const FitSetting& s : FitSettingTable()) {
      py::dict d;
      d["name"] = std::string(s.name);
      d["keyword"] = SettingLabel(s, Spelling::kKeyword);
      d["flag"] = SettingLabel(s, Spelling::kFlag);
      d["kind"] = std::string(SettingKindName(s.kind));
      static const char* const kGroups[] = {"target", "data", "route", "search"};
      d["group"] = kGroups[static_cast<int>(s.group)];
      const bool ranged = s.kind == SettingKind::kInteger || s.kind == SettingKind::kReal || s.kind == SettingKind::kSeed;
      d["range"] = ranged ? py::object(py::str(SettingRangeText(s))) : py::object(py::none());
      d["lo"] = ranged ? py::object(py::float_(s.lo)) : py::object(py::none());
      d["hi"] = ranged ? py::object(py::float_(s.hi)) : py::object(py::none());
      d["lo_open"] = s.lo_open;
      d["hi_open"] = s.hi_open;
      const std::string fallback = SettingDefault(s);
      d["default"] = fallback.empty() ? py::object(py::none()) : py::object(py::str(fallback));
      d["required"] = s.required;
      d["help"] = std::string(s.help);
      d["choices"] = s.choices ? py::object(py::str(s.choices())) : py::object(py::none());
      out.append(d);
    }
    return out;
  }, "The fit settings' table (calib/fitters/fit_settings.hpp), one dict per setting.");
}

}  // namespace calib::python
