#include "options/fit_options.hpp"

#include <limits>

#include "calib/error.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

const char* const kDeFlags[] = {"--de-strategy", "--de-popsize", "--de-mutation", "--de-recombination",
                                "--de-tol",      "--de-atol",    "--de-maxiter",  "--de-init",
                                "--de-updating", "--de-polish",  "--threads"};
const char* const kNloptFlags[] = {"--nlopt-algorithm", "--nlopt-maxeval"};

bool Given(const CLI::App& app, const char* flag) {
  const CLI::Option* o = app.get_option_no_throw(flag);
  return o != nullptr && o->count() > 0;
}

void RefuseIfGiven(const CLI::App& app, const char* flag, const std::string& why) {
  if (Given(app, flag)) ThrowUsage(std::string(flag) + " does not apply here: " + why);
}

// The DE and NLopt flags, shared by both tasks.
void ApplySearchFlags(const MethodSettingFlags& f, DeOptions* de, NloptOptions* nlopt) {
  de->strategy = ParseDeStrategy(f.de_strategy, "--de-strategy");
  de->popsize = f.de_popsize;
  std::tie(de->mutation_lo, de->mutation_hi) = ParseMutation(f.de_mutation, "--de-mutation");
  de->recombination = f.de_recombination;
  de->tol = f.de_tol;
  de->atol = f.de_atol;
  de->maxiter = f.de_maxiter;
  de->init = ParseDeInit(f.de_init, "--de-init");
  de->updating = ParseDeUpdating(f.de_updating, "--de-updating");
  if (f.de_polish == "none") de->polish = false;
  else if (f.de_polish != "ceres") ThrowUsage("--de-polish: '" + f.de_polish + "' must be ceres or none");
  de->threads = f.threads;
  nlopt->algorithm = ParseNloptAlgorithm(f.nlopt_algorithm, "--nlopt-algorithm");
}

// The fitter-specific flags apply to their fitter only; none applies to a
// closed-form method, nor does --fitter (a sweep's --fitter, which serves
// every method it fits, is not checked here).
void RefuseOtherFittersFlags(const CLI::App& app, Fitter fitter, bool closed_form, const std::string& method) {
  if (closed_form) {
    RefuseIfGiven(app, "--fitter", method + " is fitted in closed form; no fitter searches it");
    for (const char* flag : kDeFlags) RefuseIfGiven(app, flag, method + " is fitted in closed form");
    for (const char* flag : kNloptFlags) RefuseIfGiven(app, flag, method + " is fitted in closed form");
    return;
  }
  if (fitter != Fitter::kDe)
    for (const char* flag : kDeFlags) RefuseIfGiven(app, flag, "it sets differential evolution (--fitter de)");
  if (fitter != Fitter::kNlopt)
    for (const char* flag : kNloptFlags) RefuseIfGiven(app, flag, "it sets NLopt (--fitter nlopt)");
}

void RefuseInapplicableFlags(const CLI::App& app, const ClassificationFitOptions& o) {
  const std::string method(ClsMethodName(o.method));
  RefuseIfGiven(app, "--mca-variant", "it sets the MCA objective of --task reg");
  if (o.method != ClsMethod::kHB) RefuseIfGiven(app, "--hb-bins", "it sets HB, not " + method);
  if (!HasAngleSearch(o.method))
    RefuseIfGiven(app, "--da-ir-search", "it sets the search of DA-IR's feature, not " + method);
  if (o.method == ClsMethod::kIR || o.method == ClsMethod::kHB)
    RefuseIfGiven(app, "--bounds", method + " has no parameters to bound");
  if (o.scope != Scope::kClasswise) RefuseIfGiven(app, "--min-class-samples", "it sets --scope classwise");
  if (!IsDensityAware(o.method)) RefuseIfGiven(app, "--gamma", method + " does not use the density");
  else if (!maps::UsesGamma(maps::TraitsOf(o.method)))
    RefuseIfGiven(app, "--gamma", method + "'s isotonic map has no gain phi_gamma");
  RefuseOtherFittersFlags(app, o.fitter, o.method == ClsMethod::kIR || o.method == ClsMethod::kHB, method);
}

void RefuseInapplicableFlags(const CLI::App& app, const RegressionFitOptions& o) {
  const std::string method(RegMethodName(o.method));
  RefuseIfGiven(app, "--hb-bins", "it sets HB of --task cls");
  RefuseIfGiven(app, "--da-ir-search", "it sets DA-IR of --task cls");
  if (o.loss != VarianceLoss::kMca) RefuseIfGiven(app, "--mca-variant", "it sets --objective mca");
  if (o.scope != Scope::kClasswise) RefuseIfGiven(app, "--min-class-samples", "it sets --scope classwise");
  if (!IsDensityAware(o.method)) RefuseIfGiven(app, "--gamma", method + " does not use the density");
  RefuseOtherFittersFlags(app, o.fitter, false, method);
}

// The members both tasks' options share, then their check.
template <typename Options, typename Method>
void SetCommon(const MethodSettingFlags& f, const FitTarget<Method>& target, Options* o) {
  o->method = target.method;
  o->scope = target.scope;
  o->thresholds = target.thresholds;
  o->gamma = target.gamma;
  o->fitter = target.fitter;
  o->seed = f.seed;
  o->min_class_samples = f.min_class_samples;
  ApplySearchFlags(f, &o->de, &o->nlopt);
}

template <typename Options>
void Check(const Options& o, const CLI::App* given) {
  if (given) RefuseInapplicableFlags(*given, o);
  std::string why;
  if (!o.IsValid(&why)) ThrowUsage(why);
}

}  // namespace

void RegisterMethodSettingFlags(CLI::App& app, MethodSettingFlags* f) {
  app.add_option("--fitter", f->fitter, "auto (multi-start Newton; docs/fitting.md), de, nlopt or ceres")->capture_default_str();
  app.add_option("--objective", f->objective, "cls: nll (default) or brier; reg: mca (default) or gaussian-nll");
  app.add_option("--mca-variant", f->mca_variant, "reg MCA objective: design or uncertainty-toolbox")
      ->capture_default_str();
  app.add_option("--seed", f->seed, "seed; the same seed gives the same artefact")
      ->check(Seed())
      ->capture_default_str();
  app.add_option("--min-class-samples", f->min_class_samples,
                 "class-wise: smaller classes fall back to the global fit")
      ->check(IntegerIn(1, 1'000'000'000))
      ->capture_default_str();
  app.add_option("--hb-bins", f->hb_bins, "equal-mass bins of HB")->check(IntegerIn(1, 10'000))->capture_default_str();
  app.add_option("--bounds", f->bounds, "search bounds, e.g. T=0.1:10,s_T=-5:5");
  app.add_option("--de-strategy", f->de_strategy, "DE strategy (scipy names)")->capture_default_str();
  app.add_option("--de-popsize", f->de_popsize, "DE population multiplier")
      ->check(IntegerIn(1, DeOptions::kMaxPopsize))
      ->capture_default_str();
  app.add_option("--de-mutation", f->de_mutation, "F in (0, 2], or lo,hi with 0 <= lo < hi <= 2 for dithering")
      ->capture_default_str();
  app.add_option("--de-recombination", f->de_recombination, "crossover probability")
      ->check(RealIn(0.0, false, 1.0, false))
      ->capture_default_str();
  app.add_option("--de-tol", f->de_tol, "relative convergence tolerance")
      ->check(RealIn(0.0, false, kInf, true))
      ->capture_default_str();
  app.add_option("--de-atol", f->de_atol, "absolute convergence tolerance")
      ->check(RealIn(0.0, false, kInf, true))
      ->capture_default_str();
  app.add_option("--de-maxiter", f->de_maxiter, "maximum generations")
      ->check(IntegerIn(1, 1'000'000))
      ->capture_default_str();
  app.add_option("--de-init", f->de_init, "latinhypercube, sobol or random")->capture_default_str();
  app.add_option("--de-updating", f->de_updating, "immediate or deferred (parallel)")->capture_default_str();
  app.add_option("--de-polish", f->de_polish, "ceres or none")->capture_default_str();
  app.add_option("--nlopt-algorithm", f->nlopt_algorithm, "GN_CRS2_LM, GN_ISRES, GN_DIRECT_L or G_MLSL_LDS")
      ->capture_default_str();
  app.add_option("--nlopt-maxeval", f->nlopt_maxeval, "NLopt evaluation budget (default 20000; 2000 for DA-IR)")
      ->check(IntegerIn(1, 100'000'000));
  app.add_option("--da-ir-search", f->da_ir_search,
                 "DA-IR: angle (search the direction of (w_s, w_d): the same minimum in one dimension) "
                 "or full (all three parameters)")
      ->capture_default_str();
  app.add_option("--threads", f->threads, "threads for DE population evaluation (0 = all)")
      ->check(IntegerIn(0, 1024))
      ->capture_default_str();
}

ClassificationFitOptions MakeClassificationFitOptions(const MethodSettingFlags& f,
                                                      const ClassificationTarget& target, const CLI::App* given) {
  ClassificationFitOptions o;
  SetCommon(f, target, &o);
  o.loss = f.objective.empty() ? ConfidenceLoss::kNll : ParseConfidenceLoss(f.objective, "--objective (--task cls)");
  o.hb_bins = f.hb_bins;
  if (f.da_ir_search == "angle") o.feature_search = FeatureSearch::kAngle;
  else if (f.da_ir_search == "full") o.feature_search = FeatureSearch::kFull;
  else ThrowUsage("--da-ir-search: '" + f.da_ir_search + "' must be angle or full");
  o.bounds = f.bounds.empty() ? decltype(o.bounds){} : ParseBounds(f.bounds, "--bounds");
  // Each evaluation of a non-smooth search (DA-IR) refits an isotonic map (a
  // sort of the slice), and its piecewise-constant objective never meets
  // NLopt's ftol: a smaller default budget keeps the fit in minutes.
  o.nlopt.max_evaluations = f.nlopt_maxeval.value_or(IsSmooth(o.method) ? 20000 : 2000);
  Check(o, given);
  return o;
}

RegressionFitOptions MakeRegressionFitOptions(const MethodSettingFlags& f, const RegressionTarget& target,
                                              const CLI::App* given) {
  RegressionFitOptions o;
  SetCommon(f, target, &o);
  o.loss = f.objective.empty() ? VarianceLoss::kMca : ParseVarianceLoss(f.objective, "--objective (--task reg)");
  o.mca_variant = ParseMcaVariant(f.mca_variant, "--mca-variant");
  if (!f.bounds.empty())
    ThrowUsage("--bounds does not apply here: it sets --task cls; regression bounds scale with the data");
  o.nlopt.max_evaluations = f.nlopt_maxeval.value_or(20000);
  Check(o, given);
  return o;
}

}  // namespace calib::app
