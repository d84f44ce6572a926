#include "options/fit_options.hpp"

#include "calib/error.hpp"

namespace calib::app {

CLI::Validator SettingValidator(std::string_view name) {
  const FitSetting* setting = &FitSettingNamed(name);
  return CLI::Validator(
      [setting](std::string& text) -> std::string {
        try {
          CheckedSetting(*setting, SettingInput::Text(text), Spelling::kFlag);
        } catch (const Error& e) {
          // CLI11 puts the flag in front of the message itself.
          const std::string label = SettingLabel(*setting, Spelling::kFlag) + ": ";
          const std::string what = e.what();
          return what.rfind(label, 0) == 0 ? what.substr(label.size()) : what;
        }
        return {};
      },
      std::string(SettingKindName(setting->kind)));
}

void FitSettingFlags::Add(CLI::App& app, const FitSetting& setting) {
  std::string help(setting.help);
  if (setting.choices && setting.kind == SettingKind::kChoice && help.find(',') == std::string::npos &&
      help.find(" or ") == std::string::npos)
    help += " (" + setting.choices() + ")";
  // Not bound to a variable: the text goes to the table as given.
  CLI::Option* option = app.add_option(SettingLabel(setting, Spelling::kFlag))->description(help);
  switch (setting.kind) {
    case SettingKind::kInteger: option->type_name("INT in " + SettingRangeText(setting)); break;
    case SettingKind::kReal: option->type_name("NUMBER in " + SettingRangeText(setting)); break;
    case SettingKind::kSeed: option->type_name("UINT64"); break;
    case SettingKind::kChoice: option->type_name("NAME"); break;
    case SettingKind::kText: option->type_name("TEXT"); break;
  }
  if (setting.required) option->required();
  const std::string fallback = SettingDefault(setting);
  if (!fallback.empty()) option->default_str(fallback);
  flags_.push_back({&setting, option});
}

void FitSettingFlags::Register(CLI::App& app, std::initializer_list<std::string_view> names) {
  for (std::string_view name : names) Add(app, FitSettingNamed(name));
}

void FitSettingFlags::RegisterAll(CLI::App& app) {
  for (const FitSetting& setting : FitSettingTable()) Add(app, setting);
}

FitSettingInputs FitSettingFlags::Given() const {
  FitSettingInputs given;
  for (const Flag& f : flags_)
    if (const std::string* text = Text(f.setting->name)) given.Give(f.setting->name, SettingInput::Text(*text));
  return given;
}

const std::string* FitSettingFlags::Text(std::string_view name) const {
  for (const Flag& f : flags_) {
    if (f.setting->name != name) continue;
    if (f.option->count() == 0 || f.option->results().empty()) return nullptr;
    return &f.option->results().back();
  }
  return nullptr;
}

}  // namespace calib::app
