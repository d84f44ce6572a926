// Python values to fit settings (calib/fitters/fit_settings.hpp): every
// keyword of calib.fit, calib.evaluate and the estimators passes through the
// settings table, typed, so a bad value gets the command line's refusal and
// message with the keyword's name (de_popsize) for the flag's (--de-popsize).
// What is Python's own is settled here: a bool is no number, a str is no
// number, numpy's scalars are the numbers they hold, an int of any size
// keeps its digits, a str that is not UTF-8 is refused; structured values
// (a threshold list, a mutation pair, a bounds dict) are written in the
// setting's text, exactly (shortest round-trip decimals), for the table's
// parser.
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "calib/fitters/fit_settings.hpp"

namespace calib::python {

// `value` as the input of `setting`; a usage Error (ValueError) naming the
// keyword when its type cannot hold the setting's kind.
SettingInput SettingInputOf(const FitSetting& setting, pybind11::handle value);

// The keywords of `kwargs` that are not None, each a table setting (an
// unknown keyword is a usage Error listing the table's).
FitSettingInputs SettingInputsOf(const pybind11::dict& kwargs);

// calib._calib.fit_settings(): the table as a list of dicts (name, keyword,
// flag, kind, group, range, default, required, help, choices).
void RegisterSettings(pybind11::module_& m);

}  // namespace calib::python
