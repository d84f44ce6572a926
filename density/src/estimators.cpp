// The registry of estimators and the settings they all share.
#include <array>
#include <limits>

#include "calib/density/estimator.hpp"
#include "calib/error.hpp"
#include "estimator_definitions.hpp"

namespace calib::density {
namespace {

constexpr std::array<std::string_view, 2> kNormalizeChoices = {"marginal", "class"};

const std::array<SettingSpec, 2> kCommonSettings = {{
    {"min_class_samples", SettingKind::kInteger, 50, 1, 1e9, false, {}, {},
     "a class with fewer training queries uses the fit on all classes' queries"},
    {"normalize", SettingKind::kChoice, 0, 0, 0, false, kNormalizeChoices, "marginal",
     "what the density normalises: marginal, the prior-weighted marginal log q(z) with the quantiles of its values on the class's training queries (the paper); class, the predicted class's own log q_c(z) with the quantiles of log q_c on them"},
}};

}  // namespace

const NamedArray& ParameterSet::Get(std::string_view name, const std::vector<Eigen::Index>& shape,
                                    const std::string& what) const {
  for (const NamedArray& a : arrays) {
    if (a.name != name) continue;
    Eigen::Index size = 1;
    for (Eigen::Index s : shape) size *= s;
    if (a.shape != shape || a.values.size() != size) {
      std::string want;
      for (size_t k = 0; k < shape.size(); ++k) want += (k ? ", " : "") + std::to_string(shape[k]);
      ThrowInvalidData(what + ": array '" + std::string(name) + "' must have shape [" + want + "]");
    }
    return a;
  }
  ThrowInvalidData(what + ": array '" + std::string(name) + "' is missing");
}

std::span<const EstimatorDefinition* const> Estimators() {
  static const std::array<const EstimatorDefinition*, 3> all = {&GdaEstimator(), &GmmEstimator(),
                                                                 &FlowEstimator()};
  return all;
}

const EstimatorDefinition* FindEstimator(std::string_view name) {
  for (const EstimatorDefinition* e : Estimators()) {
    if (e->name == name) return e;
  }
  return nullptr;
}

std::string EstimatorNames() {
  std::string out;
  for (const EstimatorDefinition* e : Estimators()) out += (out.empty() ? "" : ", ") + std::string(e->name);
  return out;
}

std::span<const SettingSpec> CommonSettingSpecs() { return kCommonSettings; }

Settings DefaultSettings(const EstimatorDefinition& estimator) {
  std::vector<const SettingSpec*> specs;
  for (const SettingSpec& s : CommonSettingSpecs()) specs.push_back(&s);
  for (const SettingSpec& s : estimator.settings) specs.push_back(&s);
  return Settings(std::move(specs));
}

}  // namespace calib::density
