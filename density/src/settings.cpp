#include "calib/density/settings.hpp"

#include <cassert>
#include <charconv>
#include <cmath>
#include <sstream>

#include "calib/error.hpp"

namespace calib::density {
namespace {

std::string Describe(const SettingSpec& spec) {
  std::ostringstream out;
  if (spec.kind == SettingKind::kChoice) {
    out << "one of ";
    for (size_t k = 0; k < spec.choices.size(); ++k) out << (k ? ", " : "") << spec.choices[k];
    return out.str();
  }
  out.precision(17);
  out << (spec.kind == SettingKind::kInteger ? "an integer in " : "a number in ")
      << (spec.min_open ? "(" : "[") << spec.min << ", " << spec.max << "]";
  return out.str();
}

std::string NumberText(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

}  // namespace

std::string FlagOf(std::string_view setting_name) {
  std::string flag = "--";
  for (char c : setting_name) flag += c == '_' ? '-' : c;
  return flag;
}

Settings::Settings(std::vector<const SettingSpec*> specs) : specs_(std::move(specs)) {
  values_.resize(specs_.size());
  for (size_t k = 0; k < specs_.size(); ++k) {
    values_[k].number = specs_[k]->default_number;
    values_[k].choice = std::string(specs_[k]->default_choice);
  }
}

const SettingSpec* Settings::Find(std::string_view name) const {
  for (const SettingSpec* spec : specs_) {
    if (spec->name == name) return spec;
  }
  return nullptr;
}

std::size_t Settings::IndexOf(std::string_view name) const {
  for (size_t k = 0; k < specs_.size(); ++k) {
    if (specs_[k]->name == name) return k;
  }
  assert(false && "unknown setting");
  return 0;
}

void Settings::Set(std::string_view name, std::string_view text, const std::string& what) {
  const SettingSpec* spec = Find(name);
  if (!spec) ThrowUsage(what + ": no setting '" + std::string(name) + "' for this estimator");
  if (spec->kind == SettingKind::kChoice) {
    for (std::string_view choice : spec->choices) {
      if (choice == text) {
        values_[IndexOf(name)].choice = std::string(text);
        return;
      }
    }
    ThrowUsage(what + ": '" + std::string(text) + "' is not " + Describe(*spec));
  }
  double value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || text.empty()) {
    ThrowUsage(what + ": '" + std::string(text) + "' is not a number; give " + Describe(*spec));
  }
  SetNumber(name, value, what);
}

void Settings::SetNumber(std::string_view name, double value, const std::string& what) {
  const SettingSpec* spec = Find(name);
  if (!spec) ThrowUsage(what + ": no setting '" + std::string(name) + "' for this estimator");
  if (spec->kind == SettingKind::kChoice) ThrowUsage(what + ": give " + Describe(*spec));
  const bool integral = spec->kind != SettingKind::kInteger || value == std::floor(value);
  const bool above_min = spec->min_open ? value > spec->min : value >= spec->min;
  if (!std::isfinite(value) || !integral || !above_min || value > spec->max) {
    ThrowUsage(what + ": " + NumberText(value) + " is not " + Describe(*spec));
  }
  values_[IndexOf(name)].number = value;
}

double Settings::Real(std::string_view name) const { return values_[IndexOf(name)].number; }

std::int64_t Settings::Integer(std::string_view name) const {
  return static_cast<std::int64_t>(values_[IndexOf(name)].number);
}

const std::string& Settings::Choice(std::string_view name) const {
  return values_[IndexOf(name)].choice;
}

std::string Settings::Text(std::string_view name) const {
  const std::size_t k = IndexOf(name);
  return specs_[k]->kind == SettingKind::kChoice ? values_[k].choice : NumberText(values_[k].number);
}

bool Settings::operator==(const Settings& other) const {
  if (specs_ != other.specs_) return false;
  for (size_t k = 0; k < values_.size(); ++k) {
    if (values_[k].number != other.values_[k].number || values_[k].choice != other.values_[k].choice) {
      return false;
    }
  }
  return true;
}

}  // namespace calib::density
