// The settings of a density fit, defined once: each has a name (the Python
// keyword, the model file's key; the command line's flag is --name with '-'
// for '_'), a kind, a default, a range or a list of choices, and a help text.
// The command line, Python and the model file all read and write settings
// through these specs, so an estimator's settings are declared in one table
// (its EstimatorDefinition) and nowhere else.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace calib::density {

enum class SettingKind { kInteger, kReal, kChoice };

struct SettingSpec {
  std::string_view name;
  SettingKind kind = SettingKind::kReal;
  double default_number = 0;
  // Allowed numbers: [min, max], or (min, max] when min_open.
  double min = 0, max = 0;
  bool min_open = false;
  std::span<const std::string_view> choices = {};
  std::string_view default_choice = {};
  std::string_view help = {};
};

// "--n-components" for "n_components".
std::string FlagOf(std::string_view setting_name);

// Values for a list of specs, every one set (to its default until changed).
class Settings {
 public:
  Settings() = default;
  explicit Settings(std::vector<const SettingSpec*> specs);

  // Sets a setting from text ("3", "1e-4", "tanh"), as a flag or the model
  // file gives it. Throws Error(kUsage) naming `what` (the flag, the keyword
  // or the file) when the name is unknown or the value is out of range.
  void Set(std::string_view name, std::string_view text, const std::string& what);
  void SetNumber(std::string_view name, double value, const std::string& what);

  bool Has(std::string_view name) const { return Find(name) != nullptr; }
  double Real(std::string_view name) const;
  std::int64_t Integer(std::string_view name) const;
  const std::string& Choice(std::string_view name) const;
  // The value as text that Set reads back to the same value (numbers with
  // 17 significant digits).
  std::string Text(std::string_view name) const;

  const std::vector<const SettingSpec*>& specs() const { return specs_; }
  bool operator==(const Settings& other) const;

 private:
  struct Value {
    double number = 0;
    std::string choice;
  };
  const SettingSpec* Find(std::string_view name) const;
  std::size_t IndexOf(std::string_view name) const;
  std::vector<const SettingSpec*> specs_;
  std::vector<Value> values_;
};

}  // namespace calib::density
