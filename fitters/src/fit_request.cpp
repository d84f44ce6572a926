#include "calib/fitters/fit_request.hpp"

#include <map>

#include "calib/error.hpp"
#include "calib/fitters/setting_text.hpp"

namespace calib {
namespace {

// DA-IR's objective refits an isotonic map (a sort of the slice) at every
// evaluation and, piecewise constant, never meets NLopt's ftol: a smaller
// default budget keeps its NLopt fit in minutes.
constexpr int kDaIrNloptEvaluations = 2000;

// The syntax of a named or structured setting's text, checked with the
// other values before the target and applicability are judged, so that a
// bad value gets its own message wherever it is given. The task-dependent
// names (method, objective) are judged with the target.
void CheckText(const FitSetting& s, const std::string& text, const std::string& label) {
  const std::string_view n = s.name;
  if (n == "thresholds") ParseThresholdGrid(text, label);
  else if (n == "part") ParsePart(text, label);
  else if (n == "scope") ParseScope(text, label);
  else if (n == "fitter") ParseFitter(text, label);
  else if (n == "mca-variant") ParseMcaVariant(text, label);
  else if (n == "bounds") ParseBounds(text, label);
  else if (n == "de-strategy") ParseDeStrategy(text, label);
  else if (n == "de-mutation") ParseMutation(text, label);
  else if (n == "de-init") ParseDeInit(text, label);
  else if (n == "de-updating") ParseDeUpdating(text, label);
  else if (n == "de-polish" && text != "ceres" && text != "none")
    ThrowUsage(label + ": '" + Quoted(text) + "' must be ceres or none");
  else if (n == "nlopt-algorithm") ParseNloptAlgorithm(text, label);
  else if (n == "da-ir-search") ParseFeatureSearch(text, label);
}

// The checked values of the settings given, and the defaults of the rest.
class Values {
 public:
  Values(const FitSettingInputs& given, Spelling spelling) : spelling_(spelling) {
    for (const FitSetting& s : FitSettingTable()) {
      const SettingInput* in = given.Find(s.name);
      if (in == nullptr) continue;
      FitSettingValue value = CheckedSetting(s, *in, spelling);
      if (const auto* text = std::get_if<std::string>(&value)) CheckText(s, *text, SettingLabel(s, spelling));
      given_.emplace(s.name, std::move(value));
    }
  }

  bool Given(std::string_view name) const { return given_.count(name) > 0; }
  std::string Label(std::string_view name) const { return SettingLabel(name, spelling_); }
  Spelling spelling() const { return spelling_; }

  // The value given, else the table's default (itself checked as text).
  FitSettingValue Get(std::string_view name) const {
    const auto it = given_.find(name);
    if (it != given_.end()) return it->second;
    const FitSetting& s = FitSettingNamed(name);
    if (s.required) ThrowUsage(Label(name) + " is required: " + std::string(s.help));
    return CheckedSetting(s, SettingInput::Text(SettingDefault(s)), spelling_);
  }
  std::string Text(std::string_view name) const { return std::get<std::string>(Get(name)); }
  double Real(std::string_view name) const { return std::get<double>(Get(name)); }
  int Int(std::string_view name) const { return static_cast<int>(std::get<std::int64_t>(Get(name))); }
  std::uint64_t Seed(std::string_view name) const { return std::get<std::uint64_t>(Get(name)); }

 private:
  Spelling spelling_;
  std::map<std::string_view, FitSettingValue, std::less<>> given_;
};

Task TaskOf(const Values& v) {
  const std::string task = v.Text("task");
  if (task == "cls") return Task::kClassification;
  if (task == "reg") return Task::kRegression;
  ThrowUsage(v.Label("task") + ": '" + Quoted(task) + "' must be cls or reg");
}

// "--method (--task cls)": a name whose meaning depends on the task.
std::string UnderTask(const Values& v, std::string_view name, Task task) {
  return v.Label(name) + " (" + v.Label("task") + (task == Task::kClassification ? " cls)" : " reg)");
}

// What is fitted and by which route: what the other settings are judged by.
FitContext TargetOf(const Values& v, Task task) {
  FitContext c;
  c.task = task;
  if (task == Task::kClassification) {
    c.method = ParseClsMethodFlag(v.Text("method"), UnderTask(v, "method", task));
  } else {
    c.method = ParseRegMethodFlag(v.Text("method"), UnderTask(v, "method", task));
    c.mca_objective = !v.Given("objective") ||
                      ParseVarianceLoss(v.Text("objective"), UnderTask(v, "objective", task)) == VarianceLoss::kMca;
  }
  c.scope = ParseScope(v.Text("scope"), v.Label("scope"));
  c.fitter = ParseFitter(v.Text("fitter"), v.Label("fitter"));
  return c;
}

void RefuseUnused(const Values& v, const FitContext& c) {
  for (const FitSetting& s : FitSettingTable()) {
    if (!v.Given(s.name)) continue;
    const std::string why = UnusedBecause(s, c, v.spelling());
    if (!why.empty()) ThrowUsage(v.Label(s.name) + " does not apply here: " + why);
  }
}

// The DE and NLopt settings, shared by both tasks.
void SetSearch(const Values& v, DeOptions* de, NloptOptions* nlopt) {
  de->strategy = ParseDeStrategy(v.Text("de-strategy"), v.Label("de-strategy"));
  de->popsize = v.Int("de-popsize");
  std::tie(de->mutation_lo, de->mutation_hi) = ParseMutation(v.Text("de-mutation"), v.Label("de-mutation"));
  de->recombination = v.Real("de-recombination");
  de->tol = v.Real("de-tol");
  de->atol = v.Real("de-atol");
  de->maxiter = v.Int("de-maxiter");
  de->init = ParseDeInit(v.Text("de-init"), v.Label("de-init"));
  de->updating = ParseDeUpdating(v.Text("de-updating"), v.Label("de-updating"));
  de->polish = v.Text("de-polish") == "ceres";  // ceres or none (CheckText)
  de->threads = v.Int("threads");
  nlopt->algorithm = ParseNloptAlgorithm(v.Text("nlopt-algorithm"), v.Label("nlopt-algorithm"));
}

// The members both tasks' options share.
template <typename Options, typename Method>
void SetCommon(const Values& v, const FitContext& c, Options* o) {
  o->method = std::get<Method>(c.method);
  o->scope = c.scope;
  o->fitter = c.fitter;
  o->thresholds = ParseThresholdGrid(v.Text("thresholds"), v.Label("thresholds"));
  o->gamma = v.Given("gamma") ? v.Real("gamma") : DefaultGamma(c.task);
  o->seed = v.Seed("seed");
  o->min_class_samples = v.Int("min-class-samples");
  SetSearch(v, &o->de, &o->nlopt);
}

template <typename Options>
void Validate(const Options& o) {
  std::string why;
  if (!o.IsValid(&why)) ThrowUsage(why);
}

ClassificationFitOptions ClassificationOptionsOf(const Values& v, const FitContext& c) {
  ClassificationFitOptions o;
  SetCommon<ClassificationFitOptions, ClsMethod>(v, c, &o);
  o.loss = v.Given("objective")
               ? ParseConfidenceLoss(v.Text("objective"), UnderTask(v, "objective", c.task))
               : ConfidenceLoss::kNll;
  o.hb_bins = v.Int("hb-bins");
  o.feature_search = ParseFeatureSearch(v.Text("da-ir-search"), v.Label("da-ir-search"));
  if (v.Given("bounds")) o.bounds = ParseBounds(v.Text("bounds"), v.Label("bounds"));
  o.nlopt.max_evaluations = v.Given("nlopt-maxeval") ? v.Int("nlopt-maxeval")
                            : IsSmooth(o.method)    ? NloptOptions{}.max_evaluations
                                                    : kDaIrNloptEvaluations;
  Validate(o);
  return o;
}

RegressionFitOptions RegressionOptionsOf(const Values& v, const FitContext& c) {
  RegressionFitOptions o;
  SetCommon<RegressionFitOptions, RegMethod>(v, c, &o);
  o.loss = c.mca_objective ? VarianceLoss::kMca : VarianceLoss::kGaussianNll;
  o.mca_variant = ParseMcaVariant(v.Text("mca-variant"), v.Label("mca-variant"));
  o.nlopt.max_evaluations = v.Given("nlopt-maxeval") ? v.Int("nlopt-maxeval") : NloptOptions{}.max_evaluations;
  Validate(o);
  return o;
}

}  // namespace

FitRequest MakeFitRequest(const FitSettingInputs& given, Spelling spelling, UnusedSettings unused) {
  const Values v(given, spelling);
  FitRequest r;
  r.task = TaskOf(v);
  const FitContext c = TargetOf(v, r.task);
  if (unused == UnusedSettings::kRefuse) RefuseUnused(v, c);
  r.part = ParsePart(v.Text("part"), v.Label("part"));
  r.calib_fraction = v.Real("calib-fraction");
  if (r.task == Task::kClassification) {
    r.classification = ClassificationOptionsOf(v, c);
  } else {
    r.regression = RegressionOptionsOf(v, c);
  }
  return r;
}

}  // namespace calib
