#include "commands/sweep_fingerprint.hpp"

#include <fstream>

#include "calib/fitters/fit_settings.hpp"
#include "calib/version.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

using nlohmann::json;

json DeJson(const DeOptions& de) {
  return {{"strategy", std::string(DeStrategyName(de.strategy))},
          {"popsize", de.popsize},
          {"mutation", {de.mutation_lo, de.mutation_hi}},
          {"recombination", de.recombination},
          {"tol", de.tol},
          {"atol", de.atol},
          {"maxiter", de.maxiter},
          {"max_evaluations", de.max_evaluations},
          {"init", std::string(DeInitName(de.init))},
          {"updating", std::string(DeUpdatingName(de.updating))},
          {"polish", de.polish}};
}

json NloptJson(const NloptOptions& n) {
  return {{"algorithm", std::string(NloptAlgorithmName(n.algorithm))},
          {"max_evaluations", n.max_evaluations},
          {"ftol_rel", n.ftol_rel},
          {"xtol_rel", n.xtol_rel},
          {"population", n.population},
          {"polish", n.polish}};
}

json MultiStartJson(const MultiStartOptions& m) {
  return {{"quasi_random_starts", m.quasi_random_starts},
          {"grid_below_rows", m.grid_below_rows},
          {"agreement", m.agreement},
          {"max_iterations", m.local.max_iterations},
          {"gradient_tolerance", m.local.gradient_tolerance}};
}

json CeresJson(const CeresOptions& c) {
  return {{"max_iterations", c.max_iterations},
          {"function_tolerance", c.function_tolerance},
          {"gradient_tolerance", c.gradient_tolerance},
          {"parameter_tolerance", c.parameter_tolerance}};
}

// The route's members: what the chosen fitter reads (the settings table
// says which settings a fit uses, fit_settings.hpp). DE polishes with Ceres;
// auto runs Newton on a smooth objective and its own seeded search on the
// others (DE for DA-IR; fit_internal::FitAutoMca for MCA).
void AddRoute(json* fp, const FitContext& c, std::uint64_t seed, const DeOptions& de, const NloptOptions& nlopt,
              const CeresOptions& ceres, const MultiStartOptions& multi_start, bool smooth) {
  (*fp)["fitter"] = std::string(FitterName(c.fitter));
  if (SettingAffects("seed", c)) (*fp)["seed"] = seed;
  json settings;
  if (c.fitter == Fitter::kAuto && smooth) {
    settings["auto"] = MultiStartJson(multi_start);
  } else if (c.fitter == Fitter::kAuto || SettingAffects("de-strategy", c)) {
    settings["de"] = DeJson(de);
    if (de.polish && smooth) settings["ceres"] = CeresJson(ceres);
  } else if (SettingAffects("nlopt-algorithm", c)) {
    settings["nlopt"] = NloptJson(nlopt);
  } else {
    settings["ceres"] = CeresJson(ceres);
  }
  (*fp)["search_settings"] = settings;
}

json Common(const FitData& data, const std::vector<double>& thresholds, double gamma, Scope scope) {
  return {{"calib_version", std::string(Version())},
          {"data", {{"sha256", data.sha256}}},
          {"calib_fraction", data.calib_fraction},
          {"thresholds", thresholds},
          {"gamma", gamma},
          {"scope", std::string(ScopeName(scope))}};
}

}  // namespace

Fingerprint FitFingerprint(const ClassificationFitOptions& o, const FitData& data) {
  const FitContext c = ContextOf(o);
  json fp = Common(data, o.thresholds, o.gamma, o.scope);
  fp["method"] = "cls:" + std::string(ClsMethodName(o.method));
  fp["objective"] = std::string(ConfidenceLossName(o.loss));
  fp["min_class_samples"] = o.min_class_samples;
  if (SettingAffects("hb-bins", c)) fp["hb_bins"] = o.hb_bins;
  if (!SettingAffects("fitter", c)) {
    fp["fitter"] = "closed form";
    return fp;
  }
  json bounds = json::object();
  for (const auto& [name, range] : o.bounds) bounds[name] = {range.first, range.second};
  if (SettingAffects("bounds", c)) fp["bounds"] = bounds;
  // Only where it applies, so that the other methods' stored results stay valid.
  if (SettingAffects("da-ir-search", c)) fp["feature_search"] = std::string(FeatureSearchName(o.feature_search));
  AddRoute(&fp, c, o.seed, o.de, o.nlopt, o.ceres, o.multi_start, IsParametric(o.method));
  return fp;
}

Fingerprint FitFingerprint(const RegressionFitOptions& o, const FitData& data) {
  const FitContext c = ContextOf(o);
  json fp = Common(data, o.thresholds, o.gamma, o.scope);
  fp["method"] = "reg:" + std::string(RegMethodName(o.method));
  fp["objective"] = std::string(VarianceLossName(o.loss));
  if (SettingAffects("mca-variant", c)) fp["mca_variant"] = std::string(McaVariantName(o.mca_variant));
  fp["min_class_samples"] = o.min_class_samples;
  AddRoute(&fp, c, o.seed, o.de, o.nlopt, o.ceres, o.multi_start, o.loss == VarianceLoss::kGaussianNll);
  return fp;
}

Fingerprint EvaluationFingerprint(const EvaluatedSplit& split, const std::vector<double>& thresholds,
                                  const EvaluationOptions& options, const Fingerprint& fit) {
  json fp = {{"calib_version", std::string(Version())},
             {"data", {{"sha256", split.sha256}}},
             {"part", split.part},
             {"thresholds", thresholds},
             {"evaluation",
              {{"mca_variant", std::string(McaVariantName(options.mca_variant))},
               {"keep_curves", options.keep_curves}}},
             {"fit", fit}};
  if (split.part != "all") fp["calib_fraction"] = split.calib_fraction;
  return fp;
}

std::vector<std::string> FingerprintDifferences(const Fingerprint& stored, const Fingerprint& wanted) {
  if (!stored.is_object()) return {"no fingerprint stored"};
  std::vector<std::string> why;
  auto note = [&](const std::string& key) {
    std::string phrase = key;
    for (char& c : phrase)
      if (c == '_') c = ' ';
    why.push_back(key == "data" ? "data changed (sha256)" : phrase + " changed");
  };
  for (const auto& [key, value] : wanted.items()) {
    if (stored.contains(key) && stored[key] == value) continue;
    if (key == "fit" && value.is_object() && stored.contains(key) && stored[key].is_object()) {
      for (const auto& phrase : FingerprintDifferences(stored[key], value)) why.push_back(phrase);
    } else {
      note(key);
    }
  }
  for (const auto& [key, value] : stored.items())
    if (!wanted.contains(key)) note(key);
  return why;
}

nlohmann::json ReadRecordOrNull(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

}  // namespace calib::app
