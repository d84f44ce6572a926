// The command line's side of the fit settings (calib/fitters/fit_settings.hpp):
// each flag is registered from the table (its name, help and default) and
// its text is handed to the table unparsed, so CLI11 only maps flags onto
// the table; `calib fit`, `calib sweep` and `calib evaluate` share it.
#pragma once

#include <CLI/CLI.hpp>
#include <initializer_list>
#include <string_view>
#include <vector>

#include "calib/fitters/fit_request.hpp"
#include "calib/fitters/fit_settings.hpp"

namespace calib::app {

// A CLI11 validator that checks a flag's text as the table checks setting
// `name` (syntax and range), for a command that keeps its own default
// (calib evaluate's --calib-fraction).
CLI::Validator SettingValidator(std::string_view name);

class FitSettingFlags {
 public:
  // Registers --NAME for each named table setting.
  void Register(CLI::App& app, std::initializer_list<std::string_view> names);
  // Registers every table setting (what `calib fit` takes).
  void RegisterAll(CLI::App& app);
  // The settings given on the command line, as their text.
  FitSettingInputs Given() const;
  // The text given for `name`, or null.
  const std::string* Text(std::string_view name) const;

 private:
  struct Flag {
    const FitSetting* setting;
    CLI::Option* option;
  };
  void Add(CLI::App& app, const FitSetting& setting);
  std::vector<Flag> flags_;
};

}  // namespace calib::app
