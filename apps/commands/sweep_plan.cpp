// calib sweep's plan (sweep_plan.hpp): the jobs its flags make and the
// settings of each job's fit.
#include "commands/sweep_plan.hpp"

#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "options/flag_text.hpp"

namespace calib::app {

const maps::MethodTraits& TraitsOfMethod(Task task, const std::string& method) {
  return task == Task::kClassification ? maps::TraitsOf(*ParseClsMethod(method))
                                       : maps::TraitsOf(*ParseRegMethod(method));
}

namespace {

std::string GammaText(double g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

}  // namespace

// The jobs in their canonical order (the order shards slice).
std::vector<FitJob> PlanFits(const SweepFlags& f) {
  std::vector<std::pair<Task, std::string>> methods;
  if (f.methods == "all") {
    for (ClsMethod m : kAllClsMethods) methods.emplace_back(Task::kClassification, std::string(ClsMethodName(m)));
    for (RegMethod m : kAllRegMethods) methods.emplace_back(Task::kRegression, std::string(RegMethodName(m)));
  } else {
    for (const auto& item : ParseList(f.methods, "--methods")) {
      const auto colon = item.find(':');
      const std::string task = colon == std::string::npos ? "" : item.substr(0, colon);
      const std::string name = colon == std::string::npos ? item : item.substr(colon + 1);
      if (task == "cls" && ParseClsMethod(name)) {
        methods.emplace_back(Task::kClassification, std::string(ClsMethodName(*ParseClsMethod(name))));
      } else if (task == "reg" && ParseRegMethod(name)) {
        methods.emplace_back(Task::kRegression, std::string(RegMethodName(*ParseRegMethod(name))));
      } else {
        ThrowUsage("--methods: '" + item + "' must be cls:NAME or reg:NAME (e.g. cls:DA-TS,reg:TS), or all");
      }
    }
    for (size_t a = 0; a < methods.size(); ++a)
      for (size_t b = 0; b < a; ++b)
        if (methods[a] == methods[b]) ThrowUsage("--methods: " + methods[a].second + " is listed twice");
  }
  std::vector<Scope> scopes;
  for (const auto& s : ParseList(f.scopes, "--scopes")) scopes.push_back(ParseScope(s, "--scopes"));
  std::vector<double> gammas;
  if (f.gammas) {
    for (const auto& g : ParseList(*f.gammas, "--gamma"))
      gammas.push_back(CheckedReal("gamma", SettingInput::Text(g), Spelling::kFlag));
    for (size_t a = 0; a < gammas.size(); ++a)
      for (size_t b = 0; b < a; ++b)
        if (GammaText(gammas[a]) == GammaText(gammas[b]))
          ThrowUsage("--gamma: " + GammaText(gammas[a]) + " is listed twice (to 6 digits, as in the file names)");
  }
  std::vector<FitJob> jobs;
  bool any_density_aware = false;
  for (const auto& [task, method] : methods) {
    const bool cls = task == Task::kClassification;
    const maps::MethodTraits& traits = TraitsOfMethod(task, method);
    const bool density_aware = traits.density_aware;
    any_density_aware = any_density_aware || density_aware;
    // A map gamma does not change (DA-IR) is fitted once, at the task's
    // default gamma, whatever --gamma lists: its fits at other gammas would
    // be the same fits again.
    std::vector<double> use = maps::UsesGamma(traits) && !gammas.empty()
                                  ? gammas
                                  : std::vector<double>{cls ? 0.2 : 0.3};
    for (Scope scope : scopes) {
      for (double g : use) {
        std::string id = std::string(cls ? "cls" : "reg") + "-" + method + "-" + std::string(ScopeName(scope));
        if (density_aware) id += "-g" + GammaText(g);
        jobs.push_back({task, method, scope, g, id});
      }
    }
  }
  if (f.gammas && !any_density_aware)
    ThrowUsage("--gamma does not apply here: no method of --methods uses the density");
  return jobs;
}

namespace {

// --fitter names the route of the smooth objectives; IR and HB are closed
// form, DA-IR and the MCA fits cannot use Ceres and run DE instead.
Fitter SweepFitter(const FitJob& job, Fitter requested) {
  if (requested != Fitter::kCeres) return requested;
  if (job.task == Task::kRegression) return Fitter::kDe;  // MCA is not smooth
  const ClsMethod m = *ParseClsMethod(job.method);
  return IsSmooth(m) || maps::TraitsOf(m).num_params == 0 ? requested : Fitter::kDe;
}

}  // namespace

// The settings of one job: what the sweep was given, its target and gain,
// and its route (SweepFitter).
FitSettingInputs JobSettings(const SweepFlags& f, const FitJob& job, Fitter requested) {
  FitSettingInputs in = f.settings.Given();
  in.Give("task", SettingInput::Text(job.task == Task::kClassification ? "cls" : "reg"));
  in.Give("method", SettingInput::Text(job.method));
  in.Give("scope", SettingInput::Text(std::string(ScopeName(job.scope))));
  in.Give("gamma", SettingInput::Real(job.gamma));
  in.Give("fitter", SettingInput::Text(std::string(FitterName(SweepFitter(job, requested)))));
  return in;
}

// A setting given to the sweep that none of its jobs uses is a usage error,
// with the reason the first job gives (--da-ir-search without DA-IR).
void RefuseUnusedSweepSettings(const SweepFlags& f, const std::vector<FitJob>& jobs, Fitter requested) {
  for (const FitSetting& s : FitSettingTable()) {
    if (f.settings.Text(s.name) == nullptr || jobs.empty()) continue;
    std::string first_reason;
    bool used = false;
    for (const FitJob& job : jobs) {
      const FitRequest r = MakeFitRequest(JobSettings(f, job, requested), Spelling::kFlag, UnusedSettings::kIgnore);
      const FitContext c = r.task == Task::kClassification ? ContextOf(r.classification) : ContextOf(r.regression);
      const std::string why = UnusedBecause(s, c, Spelling::kFlag);
      used = used || why.empty();
      if (first_reason.empty()) first_reason = why;
    }
    if (!used)
      ThrowUsage(SettingLabel(s, Spelling::kFlag) + " does not apply here: no job of the sweep uses it (" +
                 first_reason + ")");
  }
}

// What a sweep was asked for, as its manifest shows it to a reader.
nlohmann::json SweepSettingsSummary(const SweepFlags& f, const std::vector<double>& grid) {
  using nlohmann::json;
  json summary = {{"data", f.inputs.data},
                  {"shifts", f.inputs.shifts},
                  {"methods", f.methods},
                  {"scopes", f.scopes},
                  {"thresholds", grid},
                  {"gamma", f.gammas ? json(*f.gammas) : json("default")},
                  {"fitter", f.fitter},
                  {"seed", f.seed},
                  {"calib_fraction", f.calib_fraction},
                  {"bootstrap", f.bootstrap.bootstrap}};
  if (f.refit.replicates > 0) summary["refit_bootstrap"] = f.refit.replicates;
  if (f.ablation.Requested()) summary["density_ablation"] = DensityAblationSummary(f.ablation);
  // Raw sources' partners, where given.
  if (!f.inputs.ground_truth.empty()) summary["gt"] = f.inputs.ground_truth;
  if (!f.inputs.query.empty()) summary["query"] = f.inputs.query;
  if (!f.inputs.shift_ground_truths.empty()) summary["shift_gt"] = f.inputs.shift_ground_truths;
  if (!f.inputs.shift_queries.empty()) summary["shift_query"] = f.inputs.shift_queries;
  return summary;
}

}  // namespace calib::app
