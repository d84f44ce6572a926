// Every fit setting in one table: its name, kind, range, default and
// applicability (which task, method, scope and fitter use it, and the reason
// a refusal gives). Every consumer takes the settings from here: `calib fit`
// and `calib sweep` register their flags from the table and hand the raw text
// to it (CLI11 only maps flags onto it), `calib evaluate` reads its part,
// fraction, grid and MCA variant through it, Python's calib.fit, calib.evaluate
// and the estimators pass their keywords to it, the fit options' IsValid
// checks the same ranges, and the sweep's fingerprint records what the table
// says a fit uses. So the same bad value gets the same refusal and message
// everywhere; only the setting's own spelling differs (--de-popsize on the
// command line, de_popsize in Python).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/split.hpp"

namespace calib {

// integer and real: a number in the setting's interval; seed: an unsigned
// 64-bit integer; choice: one of a list of names; text: a structured value
// (a threshold grid, search bounds, DE's mutation).
enum class SettingKind { kInteger, kReal, kChoice, kSeed, kText };
std::string_view SettingKindName(SettingKind kind);  // "integer", "real", ...

// How messages name a setting: the command line's flag (--de-popsize) or
// Python's keyword (de_popsize).
enum class Spelling { kFlag, kKeyword };

// What a setting belongs to: what is fitted (task, method, scope), the data
// it is fitted on (grid, part, fraction), the route (fitter, objective, seed,
// gain, class sizes), or how a route searches (an estimator's `search`).
enum class SettingGroup { kTarget, kData, kRoute, kSearch };

// The fit a setting is judged for.
struct FitContext {
  Task task = Task::kClassification;
  std::variant<ClsMethod, RegMethod> method = ClsMethod::kTS;
  Scope scope = Scope::kGlobal;
  Fitter fitter = Fitter::kDe;
  // Regression: the MCA objective (not the Gaussian NLL).
  bool mca_objective = true;
};
FitContext ContextOf(const ClassificationFitOptions& o);
FitContext ContextOf(const RegressionFitOptions& o);

struct FitSetting {
  // The flag is "--" + name, Python's keyword the name with '_' for '-'.
  std::string_view name;
  SettingKind kind;
  SettingGroup group;
  // kInteger, kReal: the interval; lo_open / hi_open exclude an end.
  double lo = 0.0, hi = 0.0;
  bool lo_open = false, hi_open = false;
  // The default as text (what the setting takes when not given), from the
  // options structs' own in-class defaults; empty where there is none
  // (required) or it depends on the fit (then `help` says so).
  std::string (*default_text)() = nullptr;
  bool required = false;
  std::string_view help;
  // Why `context` does not use the setting, spelt for `spelling`; empty when
  // it does. Null: every fit uses it.
  std::string (*unused_because)(const FitContext& context, Spelling spelling) = nullptr;
  // Whether its value changes a fit that uses it (what the sweep's
  // fingerprint records). Null: whenever used.
  bool (*affects)(const FitContext& context) = nullptr;
  // kChoice: the names it accepts ("de, nlopt, ceres"; for the method,
  // per task); null where the help lists them (objective).
  std::string (*choices)() = nullptr;
};

// The table, in the order refusals are reported.
std::span<const FitSetting> FitSettingTable();
// The entry named `name` (with '-' or '_'), or null.
const FitSetting* FindFitSetting(std::string_view name);
// The same, for a name the code knows to exist (throws kOther otherwise).
const FitSetting& FitSettingNamed(std::string_view name);
// "--de-popsize" or "de_popsize".
std::string SettingLabel(const FitSetting& setting, Spelling spelling);
std::string SettingLabel(std::string_view name, Spelling spelling);
// The interval of an integer, real or seed setting: "[1, 10000]", "[0, 1)".
std::string SettingRangeText(const FitSetting& setting);
// The default, or "" (FitSetting::default_text).
std::string SettingDefault(const FitSetting& setting);
// Whether `context` uses the setting; why not (empty when it does).
std::string UnusedBecause(const FitSetting& setting, const FitContext& context, Spelling spelling);
// Whether the setting's value changes the fit `context` describes.
bool SettingAffects(std::string_view name, const FitContext& context);

// The default gains (DESIGN section 6): 0.2 for confidences, 0.3 for variances.
double DefaultGamma(Task task);

// A setting's value as given: a flag's text, or a number that arrived as a
// number (Python), an integer as its decimal digits (any size: a Python int
// beyond 64 bits is refused with its digits in the message).
struct SettingInput {
  enum class Form { kText, kInteger, kReal };
  Form form = Form::kText;
  // kText: the text; kInteger: '-'? digits; kReal: how the number was
  // written, for messages (Python's repr), or empty for the shortest decimal.
  std::string text;
  double real = 0.0;  // kReal
  static SettingInput Text(std::string text) { return {Form::kText, std::move(text), 0.0}; }
  static SettingInput Integer(std::string digits) { return {Form::kInteger, std::move(digits), 0.0}; }
  static SettingInput Real(double v, std::string shown = {}) { return {Form::kReal, std::move(shown), v}; }
};

// A setting's checked value: kInteger int64, kSeed uint64, kReal double,
// kChoice and kText their text (names are checked where the fit is known,
// e.g. a method against its task).
using FitSettingValue = std::variant<std::int64_t, std::uint64_t, double, std::string>;

// The value of `setting` from `input`: number syntax (plain decimal) and
// range checked; a usage Error "LABEL: 'V' must be an integer in [1, 10000]"
// otherwise, V being the text given or the number written shortest.
FitSettingValue CheckedSetting(const FitSetting& setting, const SettingInput& input, Spelling spelling);
// The same for a real, integer or text setting known by name.
double CheckedReal(std::string_view name, const SettingInput& input, Spelling spelling);
std::int64_t CheckedInteger(std::string_view name, const SettingInput& input, Spelling spelling);
// Whether `value` is the setting's default for `task` (an estimator's
// parameter left at its default is no request to use the setting).
bool IsDefaultSetting(const FitSetting& setting, const FitSettingValue& value, Task task);

// For the options' IsValid: whether `v` lies in the range of setting `name`;
// when not, *error is "MEMBER must lie in RANGE".
bool InSettingRange(std::string_view name, double v, std::string_view member, std::string* error);

// The settings given, by name; a setting given twice keeps its last value.
class FitSettingInputs {
 public:
  // `name` must be a table entry (throws kOther otherwise).
  void Give(std::string_view name, SettingInput input);
  const SettingInput* Find(std::string_view name) const;
  bool Given(std::string_view name) const { return Find(name) != nullptr; }

 private:
  std::vector<std::pair<const FitSetting*, SettingInput>> given_;
};

}  // namespace calib
