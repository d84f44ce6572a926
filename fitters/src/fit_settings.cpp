#include "calib/fitters/fit_settings.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "calib/error.hpp"
#include "calib/fitters/fit_request.hpp"
#include "calib/fitters/setting_text.hpp"

namespace calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxSeed = 18446744073709551615.0;  // 2^64 - 1, as text below
std::string Spell(std::string_view name, Spelling s) { return SettingLabel(name, s); }

std::string MethodName(const FitContext& c) {
  return std::visit([](auto m) { return std::string(maps::TraitsOf(m).name); }, c.method);
}
const maps::MethodTraits& TraitsOf(const FitContext& c) {
  return std::visit([](auto m) -> const maps::MethodTraits& { return maps::TraitsOf(m); }, c.method);
}
bool Classification(const FitContext& c) { return c.task == Task::kClassification; }
// IR and HB: fitted in closed form, no fitter searches them.
bool ClosedForm(const FitContext& c) { return Classification(c) && TraitsOf(c).num_params == 0; }

// --- Why a fit does not use a setting (empty: it does) ---

std::string UnusedGamma(const FitContext& c, Spelling) {
  if (!TraitsOf(c).density_aware) return MethodName(c) + " does not use the density";
  if (!maps::UsesGamma(TraitsOf(c))) return MethodName(c) + "'s isotonic map has no gain phi_gamma";
  return {};
}
std::string UnusedFitter(const FitContext& c, Spelling) {
  return ClosedForm(c) ? MethodName(c) + " is fitted in closed form; no fitter searches it" : "";
}
std::string UnusedMcaVariant(const FitContext& c, Spelling s) {
  if (Classification(c)) return "it sets the MCA objective of " + Spell("task", s) + " reg";
  return c.mca_objective ? "" : "it sets " + Spell("objective", s) + " mca";
}
std::string UnusedMinClassSamples(const FitContext& c, Spelling s) {
  return c.scope == Scope::kClasswise ? "" : "it sets " + Spell("scope", s) + " classwise";
}
std::string UnusedHbBins(const FitContext& c, Spelling s) {
  if (!Classification(c)) return "it sets HB of " + Spell("task", s) + " cls";
  return std::get<ClsMethod>(c.method) == ClsMethod::kHB ? "" : "it sets HB, not " + MethodName(c);
}
std::string UnusedBounds(const FitContext& c, Spelling s) {
  if (!Classification(c)) return "it sets " + Spell("task", s) + " cls; regression bounds scale with the data";
  return ClosedForm(c) ? MethodName(c) + " has no parameters to bound" : "";
}
std::string UnusedDaIrSearch(const FitContext& c, Spelling s) {
  if (!Classification(c)) return "it sets DA-IR of " + Spell("task", s) + " cls";
  return HasAngleSearch(std::get<ClsMethod>(c.method)) ? ""
                                                        : "it sets the search of DA-IR's feature, not " + MethodName(c);
}
// The DE settings (and --threads, DE's population evaluation).
std::string UnusedDe(const FitContext& c, Spelling s) {
  if (ClosedForm(c)) return MethodName(c) + " is fitted in closed form";
  return c.fitter == Fitter::kDe ? "" : "it sets differential evolution (" + Spell("fitter", s) + " de)";
}
std::string UnusedNlopt(const FitContext& c, Spelling s) {
  if (ClosedForm(c)) return MethodName(c) + " is fitted in closed form";
  return c.fitter == Fitter::kNlopt ? "" : "it sets NLopt (" + Spell("fitter", s) + " nlopt)";
}

// A smooth objective: what auto solves by Newton (the others it searches
// with a seeded route: DE for DA-IR, the scale search for MCA).
bool Smooth(const FitContext& c) {
  return Classification(c) ? IsSmooth(std::get<ClsMethod>(c.method)) : !c.mca_objective;
}

// The seed is accepted by every fit (and recorded), but only a seeded
// route's result depends on it.
bool SeedAffects(const FitContext& c) {
  if (ClosedForm(c)) return false;
  return c.fitter == Fitter::kDe || c.fitter == Fitter::kNlopt || (c.fitter == Fitter::kAuto && !Smooth(c));
}

// Threads: the same seed gives the same bits at any thread count.
bool NeverAffects(const FitContext&) { return false; }

// --- Defaults: the options structs' own ---

std::string IntText(std::int64_t v) { return std::to_string(v); }
std::string MutationText(const DeOptions& de) {
  return de.mutation_lo == de.mutation_hi ? ShortestText(de.mutation_lo)
                                          : ShortestText(de.mutation_lo) + "," + ShortestText(de.mutation_hi);
}

const FitSetting kTable[] = {
    // What is fitted.
    {"task", SettingKind::kChoice, SettingGroup::kTarget, 0, 0, false, false, nullptr, true,
     "cls (confidences) or reg (box variances)", nullptr, nullptr, [] { return std::string("cls, reg"); }},
    {"method", SettingKind::kChoice, SettingGroup::kTarget, 0, 0, false, false, nullptr, true,
     "the calibrator (calib methods lists them)", nullptr, nullptr,
     [] { return "cls: " + maps::MethodNameList<ClsMethod>() + "; reg: " + maps::MethodNameList<RegMethod>(); }},
    {"scope", SettingKind::kChoice, SettingGroup::kTarget, 0, 0, false, false, nullptr, true,
     "global or classwise", nullptr, nullptr, [] { return std::string("global, classwise"); }},
    // The data.
    {"thresholds", SettingKind::kText, SettingGroup::kData, 0, 0, false, false,
     [] { return std::string("0.05:0.60:0.05"); }, false, "GRID of fit thresholds", nullptr, nullptr, nullptr},
    {"gamma", SettingKind::kReal, SettingGroup::kRoute, maps::kGainLowest, maps::kGainUpperLimit, false, true,
     nullptr, false, "phi_gamma gain of the density-aware methods (default 0.2 cls, 0.3 reg)", &UnusedGamma,
     nullptr, nullptr},
    {"part", SettingKind::kChoice, SettingGroup::kData, 0, 0, false, false, [] { return std::string("calib"); },
     false, "calib, test or all", nullptr, nullptr, [] { return std::string("calib, test, all"); }},
    {"calib-fraction", SettingKind::kReal, SettingGroup::kData, 0.0, 1.0, true, true,
     [] { return ShortestText(FitRequest{}.calib_fraction); }, false,
     "share of samples in the calibration part", nullptr, nullptr, nullptr},
    // The route.
    {"fitter", SettingKind::kChoice, SettingGroup::kRoute, 0, 0, false, false,
     [] { return std::string(FitterName(ClassificationFitOptions{}.fitter)); }, false,
     "the route that searches the parameters", &UnusedFitter, nullptr, [] { return FitterNameList(); }},
    {"objective", SettingKind::kChoice, SettingGroup::kRoute, 0, 0, false, false, nullptr, false,
     "cls: nll (default) or brier; reg: mca (default) or gaussian-nll", nullptr, nullptr, nullptr},
    {"mca-variant", SettingKind::kChoice, SettingGroup::kRoute, 0, 0, false, false,
     [] { return std::string(McaVariantName(RegressionFitOptions{}.mca_variant)); }, false,
     "reg MCA objective: design or uncertainty-toolbox", &UnusedMcaVariant, nullptr,
     [] { return std::string("design, uncertainty-toolbox"); }},
    {"seed", SettingKind::kSeed, SettingGroup::kRoute, 0.0, kMaxSeed, false, false,
     [] { return std::to_string(ClassificationFitOptions{}.seed); }, false,
     "seed; the same seed gives the same artefact", nullptr, &SeedAffects, nullptr},
    {"min-class-samples", SettingKind::kInteger, SettingGroup::kRoute, 1, 1'000'000'000, false, false,
     [] { return IntText(ClassificationFitOptions{}.min_class_samples); }, false,
     "class-wise: smaller classes fall back to the global fit", &UnusedMinClassSamples, nullptr, nullptr},
    {"hb-bins", SettingKind::kInteger, SettingGroup::kRoute, 1, 10'000, false, false,
     [] { return IntText(ClassificationFitOptions{}.hb_bins); }, false, "equal-mass bins of HB", &UnusedHbBins,
     nullptr, nullptr},
    // How the route searches.
    {"bounds", SettingKind::kText, SettingGroup::kSearch, 0, 0, false, false, nullptr, false,
     "search bounds, e.g. T=0.1:10,s_T=-5:5 (default: the method's, calib methods)", &UnusedBounds, nullptr,
     nullptr},
    {"de-strategy", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(DeStrategyName(DeOptions{}.strategy)); }, false, "DE strategy (scipy names)",
     &UnusedDe, nullptr, [] { return DeStrategyNameList(); }},
    {"de-popsize", SettingKind::kInteger, SettingGroup::kSearch, 1, DeOptions::kMaxPopsize, false, false,
     [] { return IntText(DeOptions{}.popsize); }, false, "DE population multiplier", &UnusedDe, nullptr, nullptr},
    {"de-mutation", SettingKind::kText, SettingGroup::kSearch, 0, 0, false, false,
     [] { return MutationText(DeOptions{}); }, false,
     "F in (0, 2], or lo,hi with 0 <= lo < hi <= 2 for dithering", &UnusedDe, nullptr, nullptr},
    {"de-recombination", SettingKind::kReal, SettingGroup::kSearch, 0.0, 1.0, false, false,
     [] { return ShortestText(DeOptions{}.recombination); }, false, "crossover probability", &UnusedDe, nullptr,
     nullptr},
    {"de-tol", SettingKind::kReal, SettingGroup::kSearch, 0.0, kInf, false, true,
     [] { return ShortestText(DeOptions{}.tol); }, false, "relative convergence tolerance", &UnusedDe, nullptr,
     nullptr},
    {"de-atol", SettingKind::kReal, SettingGroup::kSearch, 0.0, kInf, false, true,
     [] { return ShortestText(DeOptions{}.atol); }, false, "absolute convergence tolerance", &UnusedDe, nullptr,
     nullptr},
    {"de-maxiter", SettingKind::kInteger, SettingGroup::kSearch, 1, 1'000'000, false, false,
     [] { return IntText(DeOptions{}.maxiter); }, false, "maximum generations", &UnusedDe, nullptr, nullptr},
    {"de-init", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(DeInitName(DeOptions{}.init)); }, false, "latinhypercube, sobol or random",
     &UnusedDe, nullptr, [] { return DeInitNameList(); }},
    {"de-updating", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(DeUpdatingName(DeOptions{}.updating)); }, false, "immediate or deferred (parallel)",
     &UnusedDe, nullptr, [] { return DeUpdatingNameList(); }},
    {"de-polish", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(DeOptions{}.polish ? "ceres" : "none"); }, false, "ceres or none", &UnusedDe,
     nullptr, [] { return std::string("ceres, none"); }},
    {"nlopt-algorithm", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(NloptAlgorithmName(NloptOptions{}.algorithm)); }, false,
     "GN_CRS2_LM, GN_ISRES, GN_DIRECT_L or G_MLSL_LDS", &UnusedNlopt, nullptr,
     [] { return NloptAlgorithmNameList(); }},
    {"nlopt-maxeval", SettingKind::kInteger, SettingGroup::kSearch, 1, 100'000'000, false, false, nullptr, false,
     "NLopt evaluation budget (default 20000; 2000 for DA-IR)", &UnusedNlopt, nullptr, nullptr},
    {"da-ir-search", SettingKind::kChoice, SettingGroup::kSearch, 0, 0, false, false,
     [] { return std::string(FeatureSearchName(ClassificationFitOptions{}.feature_search)); }, false,
     "DA-IR: angle (search the direction of (w_s, w_d): the same minimum in one dimension) or full (all three "
     "parameters)",
     &UnusedDaIrSearch, nullptr, [] { return std::string("angle, full"); }},
    {"threads", SettingKind::kInteger, SettingGroup::kSearch, 0, 1024, false, false,
     [] { return IntText(DeOptions{}.threads); }, false, "threads for DE population evaluation (0 = all)",
     &UnusedDe, &NeverAffects, nullptr},
};

std::string Canonical(std::string_view name) {
  std::string out(name);
  std::replace(out.begin(), out.end(), '_', '-');
  return out;
}

std::string RangeOf(const FitSetting& s) {
  if (s.kind == SettingKind::kSeed) return "[0, 18446744073709551615]";
  if (s.kind == SettingKind::kInteger)
    return "[" + IntText(static_cast<std::int64_t>(s.lo)) + ", " + IntText(static_cast<std::int64_t>(s.hi)) + "]";
  return IntervalText(s.lo, s.lo_open, s.hi, s.hi_open);
}

bool InInterval(const FitSetting& s, double v) {
  return (s.lo_open ? v > s.lo : v >= s.lo) && (s.hi_open ? v < s.hi : v <= s.hi);
}

[[noreturn]] void RefuseValue(const FitSetting& s, const std::string& shown, Spelling sp) {
  const char* what = s.kind == SettingKind::kReal ? "a number" : "an integer";
  ThrowUsage(SettingLabel(s, sp) + ": '" + Quoted(shown) + "' must be " + what + " in " + RangeOf(s));
}

std::int64_t CheckedIntegerValue(const FitSetting& s, const SettingInput& in, Spelling sp) {
  if (in.form == SettingInput::Form::kReal) RefuseValue(s, in.text.empty() ? ShortestText(in.real) : in.text, sp);
  const auto v = ParsePlainInteger(in.text, in.form == SettingInput::Form::kInteger || s.lo < 0);
  if (!v || static_cast<double>(*v) < s.lo || static_cast<double>(*v) > s.hi) RefuseValue(s, in.text, sp);
  return *v;
}

std::uint64_t CheckedSeedValue(const FitSetting& s, const SettingInput& in, Spelling sp) {
  if (in.form == SettingInput::Form::kReal) RefuseValue(s, in.text.empty() ? ShortestText(in.real) : in.text, sp);
  const auto v = ParseUnsignedInteger(in.text);
  if (!v) RefuseValue(s, in.text, sp);
  return *v;
}

double CheckedRealValue(const FitSetting& s, const SettingInput& in, Spelling sp) {
  if (in.form == SettingInput::Form::kReal) {
    if (!std::isfinite(in.real) || !InInterval(s, in.real))
      RefuseValue(s, in.text.empty() ? ShortestText(in.real) : in.text, sp);
    return in.real;
  }
  std::optional<double> v;
  if (in.form == SettingInput::Form::kText) {
    v = ParsePlainDecimal(in.text, s.lo < 0.0);
  } else if (ParsePlainDecimal(in.text, true)) {
    // An integer of any size, rounded to the nearest double as Python's
    // float() rounds it.
    v = std::strtod(in.text.c_str(), nullptr);
  }
  if (!v || !std::isfinite(*v) || !InInterval(s, *v)) RefuseValue(s, in.text, sp);
  return *v;
}

}  // namespace

std::string_view SettingKindName(SettingKind kind) {
  switch (kind) {
    case SettingKind::kInteger: return "integer";
    case SettingKind::kReal: return "real";
    case SettingKind::kChoice: return "choice";
    case SettingKind::kSeed: return "seed";
    case SettingKind::kText: return "text";
  }
  return "?";
}

FitContext ContextOf(const ClassificationFitOptions& o) {
  return {Task::kClassification, o.method, o.scope, o.fitter, false};
}

FitContext ContextOf(const RegressionFitOptions& o) {
  return {Task::kRegression, o.method, o.scope, o.fitter, o.loss == VarianceLoss::kMca};
}

std::span<const FitSetting> FitSettingTable() { return kTable; }

const FitSetting* FindFitSetting(std::string_view name) {
  const std::string canonical = Canonical(name);
  for (const FitSetting& s : kTable)
    if (s.name == canonical) return &s;
  return nullptr;
}

const FitSetting& FitSettingNamed(std::string_view name) {
  if (const FitSetting* s = FindFitSetting(name)) return *s;
  throw Error(ErrorCode::kOther, "FitSettingNamed: '" + std::string(name) + "' is not a fit setting");
}

std::string SettingLabel(std::string_view name, Spelling spelling) {
  if (spelling == Spelling::kFlag) return "--" + Canonical(name);
  std::string keyword(name);
  std::replace(keyword.begin(), keyword.end(), '-', '_');
  return keyword;
}

std::string SettingLabel(const FitSetting& setting, Spelling spelling) {
  return SettingLabel(setting.name, spelling);
}

std::string SettingRangeText(const FitSetting& setting) { return RangeOf(setting); }

std::string SettingDefault(const FitSetting& setting) {
  return setting.default_text ? setting.default_text() : std::string();
}

std::string UnusedBecause(const FitSetting& setting, const FitContext& context, Spelling spelling) {
  return setting.unused_because ? setting.unused_because(context, spelling) : std::string();
}

bool SettingAffects(std::string_view name, const FitContext& context) {
  const FitSetting& s = FitSettingNamed(name);
  if (!UnusedBecause(s, context, Spelling::kFlag).empty()) return false;
  return s.affects == nullptr || s.affects(context);
}

double DefaultGamma(Task task) {
  return task == Task::kClassification ? ClassificationFitOptions{}.gamma : RegressionFitOptions{}.gamma;
}

FitSettingValue CheckedSetting(const FitSetting& setting, const SettingInput& input, Spelling spelling) {
  switch (setting.kind) {
    case SettingKind::kInteger: return CheckedIntegerValue(setting, input, spelling);
    case SettingKind::kSeed: return CheckedSeedValue(setting, input, spelling);
    case SettingKind::kReal: return CheckedRealValue(setting, input, spelling);
    case SettingKind::kChoice:
    case SettingKind::kText:
      if (input.form != SettingInput::Form::kText)
        ThrowUsage(SettingLabel(setting, spelling) + ": expected text, not a number");
      return input.text;
  }
  return input.text;
}

double CheckedReal(std::string_view name, const SettingInput& input, Spelling spelling) {
  return std::get<double>(CheckedSetting(FitSettingNamed(name), input, spelling));
}

std::int64_t CheckedInteger(std::string_view name, const SettingInput& input, Spelling spelling) {
  return std::get<std::int64_t>(CheckedSetting(FitSettingNamed(name), input, spelling));
}

bool IsDefaultSetting(const FitSetting& setting, const FitSettingValue& value, Task task) {
  if (setting.name == "gamma") return std::get<double>(value) == DefaultGamma(task);
  if (setting.name == "objective")
    return std::get<std::string>(value) == (task == Task::kClassification ? "nll" : "mca");
  const std::string text = SettingDefault(setting);
  if (text.empty()) return false;
  return CheckedSetting(setting, SettingInput::Text(text), Spelling::kFlag) == value;
}

bool InSettingRange(std::string_view name, double v, std::string_view member, std::string* error) {
  const FitSetting& s = FitSettingNamed(name);
  if (std::isfinite(v) && InInterval(s, v)) return true;
  *error = std::string(member) + (s.kind == SettingKind::kReal ? " must be a finite number in " : " must lie in ") +
           RangeOf(s);
  return false;
}

void FitSettingInputs::Give(std::string_view name, SettingInput input) {
  const FitSetting* s = &FitSettingNamed(name);
  for (auto& [setting, value] : given_) {
    if (setting == s) {
      value = std::move(input);
      return;
    }
  }
  given_.emplace_back(s, std::move(input));
}

const SettingInput* FitSettingInputs::Find(std::string_view name) const {
  const FitSetting* s = &FitSettingNamed(name);
  for (const auto& [setting, value] : given_)
    if (setting == s) return &value;
  return nullptr;
}

}  // namespace calib
