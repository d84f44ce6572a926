#include <iomanip>
#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/grid.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/sha256.hpp"
#include "calib/split.hpp"
#include "commands/commands.hpp"

namespace calib::app {
namespace {

struct FitFlags {
  std::string data, task, method, scope, out;
  std::string thresholds = "0.05:0.60:0.05";
  std::optional<double> gamma;
  std::string fitter = "de";
  std::string objective;  // default: nll (cls), mca (reg)
  std::string mca_variant = "design";
  std::uint64_t seed = 0;
  std::string part = "calib";
  double calib_fraction = 0.4;
  int min_class_samples = 50;
  int hb_bins = 15;
  std::string bounds;
  std::string de_strategy = "best1bin";
  int de_popsize = 15;
  std::string de_mutation = "0.5,1";
  double de_recombination = 0.7;
  double de_tol = 0.01;
  double de_atol = 0.0;
  int de_maxiter = 1000;
  std::string de_init = "latinhypercube";
  std::string de_updating = "immediate";
  std::string de_polish = "ceres";
  std::string nlopt_algorithm = "GN_CRS2_LM";
  int nlopt_maxeval = 0;  // 0: 20000 for smooth objectives, 2000 for DA-IR
  int threads = 0;
  bool quiet = false;
};

// "lo,hi" or "F".
void ParseMutation(const std::string& text, DeOptions* de) {
  std::istringstream in(text);
  std::string a, b;
  std::getline(in, a, ',');
  std::getline(in, b);
  try {
    size_t used = 0;
    de->mutation_lo = std::stod(a, &used);
    if (used != a.size()) throw std::invalid_argument(a);
    de->mutation_hi = de->mutation_lo;
    if (!b.empty()) {
      de->mutation_hi = std::stod(b, &used);
      if (used != b.size()) throw std::invalid_argument(b);
      // scipy accepts the pair in either order.
      if (de->mutation_hi < de->mutation_lo) std::swap(de->mutation_lo, de->mutation_hi);
    }
  } catch (const std::exception&) {
    ThrowUsage("--de-mutation: '" + text + "' must be F (e.g. 0.8) or lo,hi (e.g. 0.5,1)");
  }
}

// "T=0.1:10,s_T=-5:5".
std::map<std::string, std::pair<double, double>> ParseBounds(const std::string& text) {
  std::map<std::string, std::pair<double, double>> out;
  if (text.empty()) return out;
  std::istringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto eq = item.find('='), colon = item.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq) {
      ThrowUsage("--bounds: '" + item + "' must be name=lo:hi, e.g. T=0.1:10");
    }
    try {
      out[item.substr(0, eq)] = {std::stod(item.substr(eq + 1, colon - eq - 1)),
                                 std::stod(item.substr(colon + 1))};
    } catch (const std::exception&) {
      ThrowUsage("--bounds: '" + item + "' has a bound that is not a number");
    }
  }
  return out;
}

template <typename T>
T Require(std::optional<T> v, const std::string& flag, const std::string& text,
          const std::string& choices) {
  if (!v) ThrowUsage(flag + ": '" + text + "' is not one of " + choices);
  return *v;
}

std::string ParamsText(const ClassificationCalibrator& c) {
  std::ostringstream s;
  s << std::setprecision(5);
  const auto names = ParameterNames(c.method);
  for (size_t j = 0; j < names.size(); ++j) s << (j ? " " : "") << names[j] << "=" << c.params[j];
  const maps::FitKind kind = maps::TraitsOf(c.method).kind;
  if (kind == maps::FitKind::kIsotonic)
    s << (names.empty() ? "" : " ") << c.isotonic.x.size() << " isotonic points";
  if (kind == maps::FitKind::kHistogram) s << c.histogram.values.size() << " bins";
  return s.str();
}

// The DE and NLopt flags, shared by both tasks.
void ApplySearchFlags(const FitFlags& f, DeOptions* de, NloptOptions* nlopt) {
  de->strategy = Require(ParseDeStrategy(f.de_strategy), "--de-strategy", f.de_strategy,
                         "best1bin, rand1bin, currenttobest1bin, randtobest1bin, best2bin, "
                         "rand2bin (or the *exp variants)");
  de->popsize = f.de_popsize;
  ParseMutation(f.de_mutation, de);
  de->recombination = f.de_recombination;
  de->tol = f.de_tol;
  de->atol = f.de_atol;
  de->maxiter = f.de_maxiter;
  de->init = Require(ParseDeInit(f.de_init), "--de-init", f.de_init, "latinhypercube, sobol, random");
  de->updating = Require(ParseDeUpdating(f.de_updating), "--de-updating", f.de_updating,
                         "immediate, deferred");
  if (f.de_polish == "none") de->polish = false;
  else if (f.de_polish != "ceres") ThrowUsage("--de-polish: '" + f.de_polish + "' must be ceres or none");
  de->threads = f.threads;
  nlopt->algorithm = Require(ParseNloptAlgorithm(f.nlopt_algorithm), "--nlopt-algorithm",
                             f.nlopt_algorithm, "GN_CRS2_LM, GN_ISRES, GN_DIRECT_L, G_MLSL_LDS");
}

struct FitInput {
  Detections d;
  std::vector<Eigen::Index> rows;
  ArtefactInput input;
};

FitInput LoadFitInput(const FitFlags& f) {
  if (!(f.calib_fraction >= 0.0 && f.calib_fraction <= 1.0))
    ThrowUsage("--calib-fraction must lie in [0, 1]");
  const Part part = ParsePart(f.part, "--part");
  FitInput in;
  in.d = io::ReadDetections(f.data);
  in.rows = SelectPart(in.d.sample, part, f.calib_fraction);
  in.input.path = f.data;
  in.input.sha256 = io::Sha256OfFile(f.data);
  in.input.part = std::string(PartName(part));
  in.input.calib_fraction = f.calib_fraction;
  in.input.n_detections = static_cast<std::int64_t>(in.rows.size());
  return in;
}

void PrintHeader(const FitFlags& f, const Artefact& a, const FitInput& in, const std::string& objective) {
  std::cout << "calib fit: " << TaskName(a.task()) << " " << a.MethodName() << " " << ScopeName(a.scope)
            << " (gamma " << a.gamma << ", fitter " << f.fitter << ", objective " << objective
            << ") on " << f.data << " part " << in.input.part << " (" << in.rows.size()
            << " detections)\n";
}

void PrintFitLine(const ThresholdFit& fit, const Artefact& a, const std::string& params,
                  const std::string& objective) {
  int fallbacks = 0;
  for (const auto& c : fit.classes) fallbacks += c.fallback;
  std::cout << "  t=" << std::setw(4) << fit.threshold << "  n=" << std::setw(7) << fit.n << "  global "
            << params << "  " << objective << "=" << std::setprecision(6) << fit.fit.objective_value
            << "  " << fit.fit.evaluations << " evals " << std::setprecision(3) << fit.fit.seconds
            << " s" << (fit.fit.converged ? "" : "  NOT CONVERGED");
  if (a.scope == Scope::kClasswise) std::cout << "  (" << fallbacks << " classes fall back)";
  std::cout << "\n";
}

Scope ParseScope(const std::string& text) {
  if (text == "global") return Scope::kGlobal;
  if (text == "classwise") return Scope::kClasswise;
  ThrowUsage("--scope: '" + text + "' must be global or classwise");
}

int RunFitRegression(const FitFlags& f) {
  RegressionFitOptions o;
  o.method = Require(ParseRegMethod(f.method), "--method", f.method, "Depth, TS, DA-TS (for --task reg)");
  o.scope = ParseScope(f.scope);
  o.thresholds = ParseThresholdGrid(f.thresholds, "--thresholds");
  o.gamma = f.gamma.value_or(0.3);
  o.fitter = Require(ParseFitter(f.fitter), "--fitter", f.fitter, "de, nlopt, ceres");
  const std::string objective = f.objective.empty() ? "mca" : f.objective;
  if (objective == "mca") o.loss = VarianceLoss::kMca;
  else if (objective == "gaussian-nll") o.loss = VarianceLoss::kGaussianNll;
  else ThrowUsage("--objective: '" + objective + "' must be mca or gaussian-nll for --task reg");
  if (f.mca_variant == "design") o.mca_variant = McaVariant::kDesign;
  else if (f.mca_variant == "uncertainty-toolbox") o.mca_variant = McaVariant::kUncertaintyToolbox;
  else ThrowUsage("--mca-variant: '" + f.mca_variant + "' must be design or uncertainty-toolbox");
  o.seed = f.seed;
  o.min_class_samples = f.min_class_samples;
  if (!f.bounds.empty()) ThrowUsage("--bounds applies to --task cls; regression bounds scale with the data");
  ApplySearchFlags(f, &o.de, &o.nlopt);
  o.nlopt.max_evaluations = f.nlopt_maxeval > 0 ? f.nlopt_maxeval : 20000;
  std::string why;
  if (!o.IsValid(&why)) ThrowUsage(why);
  const FitInput in = LoadFitInput(f);
  const Artefact a = FitRegressionArtefact(in.d, in.rows, o, in.input);
  io::WriteArtefact(f.out, a);
  if (!f.quiet) {
    PrintHeader(f, a, in, objective);
    for (const auto& fit : a.fits) {
      std::ostringstream params;
      params << std::setprecision(4);
      const auto names = ParameterNames(std::get<RegMethod>(a.method));
      for (int k : {0, 3, 6}) {
        params << kOutputNames[k] << "(";
        for (size_t j = 0; j < names.size(); ++j)
          params << (j ? " " : "") << names[j] << "=" << std::get<RegressionCalibrator>(fit.global).params[static_cast<size_t>(k)][j];
        params << ") ";
      }
      PrintFitLine(fit, a, params.str(), objective);
    }
    std::cout << "wrote " << f.out << "\n";
  }
  return 0;
}

int RunFit(const FitFlags& f) {
  if (f.task == "reg") return RunFitRegression(f);
  if (f.task != "cls") ThrowUsage("--task: '" + f.task + "' must be cls or reg");
  ClassificationFitOptions o;
  o.method = Require(ParseClsMethod(f.method), "--method", f.method,
                     "TS, PS, IR, HB, DA-TS, DA-PS, DA-IR (for --task cls)");
  o.scope = ParseScope(f.scope);
  o.thresholds = ParseThresholdGrid(f.thresholds, "--thresholds");
  o.gamma = f.gamma.value_or(0.2);
  o.fitter = Require(ParseFitter(f.fitter), "--fitter", f.fitter, "de, nlopt, ceres");
  const std::string objective = f.objective.empty() ? "nll" : f.objective;
  if (objective == "nll") o.loss = ConfidenceLoss::kNll;
  else if (objective == "brier") o.loss = ConfidenceLoss::kBrier;
  else ThrowUsage("--objective: '" + objective + "' must be nll or brier for --task cls");
  o.seed = f.seed;
  o.min_class_samples = f.min_class_samples;
  o.hb_bins = f.hb_bins;
  o.bounds = ParseBounds(f.bounds);
  ApplySearchFlags(f, &o.de, &o.nlopt);
  // Each DA-IR evaluation refits an isotonic map (a sort of the slice), and
  // its piecewise-constant objective never meets NLopt's ftol: a smaller
  // default budget keeps the fit in minutes.
  o.nlopt.max_evaluations =
      f.nlopt_maxeval > 0 ? f.nlopt_maxeval : (o.method == ClsMethod::kDAIR ? 2000 : 20000);
  std::string why;
  if (!o.IsValid(&why)) ThrowUsage(why);
  const FitInput in = LoadFitInput(f);
  const Artefact a = FitClassificationArtefact(in.d, in.rows, o, in.input);
  io::WriteArtefact(f.out, a);
  if (!f.quiet) {
    PrintHeader(f, a, in, objective);
    for (const auto& fit : a.fits) PrintFitLine(fit, a, ParamsText(std::get<ClassificationCalibrator>(fit.global)), objective);
    std::cout << "wrote " << f.out << "\n";
  }
  return 0;
}

}  // namespace

Command RegisterFit(CLI::App& app) {
  auto f = std::make_shared<FitFlags>();
  app.add_option("--data", f->data, "detections file (HDF5)")->required();
  app.add_option("--task", f->task, "cls (confidences) or reg (box variances)")->required();
  app.add_option("--method", f->method, "cls: " + maps::MethodNameList<ClsMethod>() + "; reg: " + maps::MethodNameList<RegMethod>())->required();
  app.add_option("--scope", f->scope, "global or classwise")->required();
  app.add_option("--out", f->out, "artefact to write (JSON)")->required();
  app.add_option("--thresholds", f->thresholds, "GRID of fit thresholds")->capture_default_str();
  app.add_option("--gamma", f->gamma, "phi_gamma gain of the density-aware methods (default 0.2 cls, 0.3 reg)");
  app.add_option("--fitter", f->fitter, "de, nlopt or ceres")->capture_default_str();
  app.add_option("--objective", f->objective, "cls: nll (default) or brier; reg: mca (default) or gaussian-nll");
  app.add_option("--mca-variant", f->mca_variant, "reg MCA objective: design or uncertainty-toolbox")
      ->capture_default_str();
  app.add_option("--seed", f->seed, "seed; the same seed gives the same artefact")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--part", f->part, "calib, test or all")->capture_default_str();
  app.add_option("--calib-fraction", f->calib_fraction, "share of samples in the calibration part")
      ->capture_default_str();
  app.add_option("--min-class-samples", f->min_class_samples,
                 "smaller classes fall back to the global fit")->capture_default_str();
  app.add_option("--hb-bins", f->hb_bins, "equal-mass bins of HB")->capture_default_str();
  app.add_option("--bounds", f->bounds, "search bounds, e.g. T=0.1:10,s_T=-5:5");
  app.add_option("--de-strategy", f->de_strategy, "DE strategy (scipy names)")->capture_default_str();
  app.add_option("--de-popsize", f->de_popsize, "DE population multiplier")->capture_default_str();
  app.add_option("--de-mutation", f->de_mutation, "F, or lo,hi for dithering")->capture_default_str();
  app.add_option("--de-recombination", f->de_recombination, "crossover probability")->capture_default_str();
  app.add_option("--de-tol", f->de_tol, "relative convergence tolerance")->capture_default_str();
  app.add_option("--de-atol", f->de_atol, "absolute convergence tolerance")->capture_default_str();
  app.add_option("--de-maxiter", f->de_maxiter, "maximum generations")->capture_default_str();
  app.add_option("--de-init", f->de_init, "latinhypercube, sobol or random")->capture_default_str();
  app.add_option("--de-updating", f->de_updating, "immediate or deferred (parallel)")->capture_default_str();
  app.add_option("--de-polish", f->de_polish, "ceres or none")->capture_default_str();
  app.add_option("--nlopt-algorithm", f->nlopt_algorithm,
                 "GN_CRS2_LM, GN_ISRES, GN_DIRECT_L or G_MLSL_LDS")->capture_default_str();
  app.add_option("--nlopt-maxeval", f->nlopt_maxeval, "NLopt evaluation budget (default 20000; 2000 for DA-IR)");
  app.add_option("--threads", f->threads, "threads for DE population evaluation (0 = all)")
      ->capture_default_str();
  app.add_flag("--quiet", f->quiet, "print nothing on success");
  return [f]() { return RunFit(*f); };
}

}  // namespace calib::app
