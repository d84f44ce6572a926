#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_settings.hpp"


#include <charconv>
#include <chrono>
#include <cmath>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_cost.hpp"
#include "calib/grid.hpp"
#include "calib/math.hpp"
#include "calib/version.hpp"
#include "direction_search.hpp"
#include "fit_common.hpp"

namespace calib {
namespace {

Bounds BoundsFor(const ClassificationFitOptions& o) {
  Bounds b = DefaultClassificationBounds(o.method);
  const auto& names = ParameterNames(o.method);
  for (size_t j = 0; j < names.size(); ++j) {
    const auto it = o.bounds.find(names[j]);
    if (it != o.bounds.end()) {
      b.lower[j] = it->second.first;
      b.upper[j] = it->second.second;
    }
  }
  return b;
}

// The shortest text that reads back as the same double.
std::string ExactNumber(double v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  return std::string(text, end);
}

// The search bounds as an artefact records them (its reader checks every
// parameter against them, so they are written exactly).
std::string DescribeBounds(ClsMethod m, const Bounds& b) {
  std::string s;
  const auto& names = ParameterNames(m);
  for (size_t j = 0; j < names.size(); ++j)
    s += (j ? "," : "") + names[j] + "=" + ExactNumber(b.lower[j]) + ":" + ExactNumber(b.upper[j]);
  return s;
}

// Whether the objective has no local minimum in the bounds box but the
// global one. The NLL, softplus(m) - y m, is convex in the calibrated logit
// m; PS's and Beta's m is linear in their parameters (Beta's features ln p
// and ln(1 - p) are fixed per row), so their NLL is convex on the box; TS's
// m = l / T is linear in 1 / T, so its NLL is convex in 1 / T and, 1 / T
// being monotone, has a single basin in T. The density-aware maps' tanh
// gains make basins; the Brier score is not convex in m.
bool NllHasOneBasin(const ClassificationFitOptions& o) {
  if (o.loss != ConfidenceLoss::kNll) return false;
  return o.method == ClsMethod::kTS || o.method == ClsMethod::kPS || o.method == ClsMethod::kBeta;
}

Settings SettingsOf(const ClassificationFitOptions& o, const Bounds& bounds) {
  Settings s;
  s["gamma"] = o.gamma;
  s["min_class_samples"] = static_cast<std::int64_t>(o.min_class_samples);
  s["base_seed"] = o.seed;
  const maps::MethodTraits& t = maps::TraitsOf(o.method);
  if (t.kind == maps::FitKind::kHistogram) s["hb_bins"] = static_cast<std::int64_t>(o.hb_bins);
  if (t.num_params == 0) return s;
  s["bounds"] = DescribeBounds(o.method, bounds);
  fit_internal::AddRouteSettings(o.fitter, o.de, o.nlopt, o.ceres, o.multi_start, IsParametric(o.method), &s);
  // auto searches DA-IR's angle by DE (FitAuto).
  if (o.fitter == Fitter::kAuto && !IsSmooth(o.method))
    fit_internal::AddRouteSettings(Fitter::kDe, o.de, o.nlopt, o.ceres, o.multi_start, false, &s);
  if (HasAngleSearch(o.method)) s["feature_search"] = std::string(FeatureSearchName(o.feature_search));
  if (o.fitter == Fitter::kCeres) s["start"] = std::string("identity");
  if (o.fitter == Fitter::kAuto && IsSmooth(o.method)) {
    s["starts"] = std::string(NllHasOneBasin(o) ? "warm, else identity (one basin)"
                                                : "warm, naive, identity, gain grid, sobol; then the optimum above");
  }
  return s;
}

double ClippedMeanLoss(ConfidenceLoss loss, const ConfidenceSlice& slice,
                       const ClassificationCalibrator& c) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < slice.size(); ++i)
    sum += ClippedConfidenceLoss(loss, c.Apply(slice.logit(i), slice.z(i)), slice.y(i));
  return sum / static_cast<double>(slice.size());
}

// The fit of a method without parameters: PAVA or equal-mass binning of its
// feature. Returns the fitter's name.
std::string FitClosedForm(const ClassificationFitOptions& o, const ConfidenceSlice& slice,
                          ClassificationCalibrator* out) {
  std::vector<double> u(static_cast<size_t>(slice.size())), y(u.size());
  maps::VisitMap(o.method, [&](auto tag) {
    using Map = typename decltype(tag)::type;
    if constexpr (Map::kTraits.kind != maps::FitKind::kSmooth) {
      for (Eigen::Index i = 0; i < slice.size(); ++i)
        u[static_cast<size_t>(i)] = Map::Feature(static_cast<const double*>(nullptr),
                                                 slice.logit(i), slice.z(i));
    }
  });
  for (Eigen::Index i = 0; i < slice.size(); ++i) y[static_cast<size_t>(i)] = slice.y(i);
  if (maps::TraitsOf(o.method).kind == maps::FitKind::kHistogram) {
    out->histogram = FitHistogram(u, y, o.hb_bins);
    return "binning";
  }
  out->isotonic = FitIsotonic(u, y);
  return "pava";
}

struct OneFit {
  ClassificationCalibrator calibrator;
  FitRecord record;
  std::vector<std::vector<double>> minima;  // auto: the next threshold's warm starts
  std::vector<double> naive;                // auto: where its naive start begins
};

OneFit FitOne(const ClassificationFitOptions& o, const ConfidenceSlice& slice, std::uint64_t seed,
              const Settings& settings, const std::vector<std::vector<double>>& warm,
              const std::vector<double>& naive_from) {
  OneFit out;
  out.calibrator.method = o.method;
  out.calibrator.gamma = o.gamma;
  FitRecord& rec = out.record;
  rec.objective = std::string(ConfidenceLossName(o.loss));
  rec.settings = settings;
  rec.seed = seed;
  const auto t0 = std::chrono::steady_clock::now();
  const maps::MethodTraits& traits = maps::TraitsOf(o.method);
  if (traits.num_params == 0) {
    rec.fitter = FitClosedForm(o, slice, &out.calibrator);
    rec.evaluations = 1;
    rec.converged = true;
    rec.objective_value = ClippedMeanLoss(o.loss, slice, out.calibrator);
    rec.message = "closed form";
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  }

  const FitResult r = FitConfidenceMap(o, slice, seed, warm, naive_from);
  if (!std::isfinite(r.value)) {
    throw Error(ErrorCode::kFitFailed, std::string(traits.name) +
                                           ": the fit reached no finite objective value (" +
                                           r.message + ")");
  }
  out.calibrator.params = r.x;
  if (traits.kind == maps::FitKind::kIsotonic)
    out.calibrator.isotonic = FitIsotonicOfFeature(o.method, slice, r.x.data());
  rec.fitter = r.fitter;
  rec.evaluations = r.evaluations;
  rec.generations = r.generations;
  rec.objective_value = r.value;
  rec.converged = r.converged;
  rec.message = r.message;
  rec.starts = r.starts;
  out.minima = r.minima;
  out.naive = r.naive;
  rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

ConfidenceSlice Gather(const Detections& d, const std::vector<Eigen::Index>& rows,
                       const std::vector<double>& z) {
  ConfidenceSlice s;
  const auto n = static_cast<Eigen::Index>(rows.size());
  s.logit.resize(n);
  s.z.resize(n);
  s.y.resize(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index i = rows[static_cast<size_t>(j)];
    s.logit(j) = d.logit(i);
    s.z(j) = z[static_cast<size_t>(j)];
    s.y(j) = d.matched(i) ? 1.0 : 0.0;
  }
  return s;
}

// What the fits of threshold t (index k) use: its rows and their z, all
// (the global fit) and, class-wise, per class. The fits themselves run as
// tasks of FitClassificationArtefact.
fit_internal::ThresholdPlan FitThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                         const ClassificationFitOptions& o, double t) {
  fit_internal::ThresholdPlan plan;
  ThresholdFit& fit = plan.fit;
  fit.threshold = t;
  fit_internal::FitRows all;
  all.rows = fit_internal::RowsAtThreshold(d, rows, t);
  if (all.rows.empty()) {
    std::ostringstream msg;
    msg << "no calibration detection has sigmoid(logit) >= " << t
        << "; lower the threshold grid (--thresholds) or use a larger calibration part";
    throw Error(ErrorCode::kFitFailed, msg.str());
  }
  fit.n = static_cast<std::int64_t>(all.rows.size());
  all.z = IsDensityAware(o.method) ? fit_internal::StandardiseDensity(d, all.rows, &fit)
                                   : std::vector<double>(all.rows.size(), 0.0);
  plan.groups.push_back(std::move(all));
  if (o.scope == Scope::kClasswise) {
    const fit_internal::FitRows global = plan.groups.front();
    fit_internal::SplitByClass(d, global, o.min_class_samples, &plan);
  }
  return plan;
}

// Whether x lies within 5 % of the box's width, in every parameter, of one
// of `points`: in the basin of a minimum found already.
bool NearAny(const std::vector<double>& x, const std::vector<std::vector<double>>& points, const Bounds& b) {
  for (const std::vector<double>& p : points) {
    bool near = p.size() == x.size();
    for (size_t j = 0; near && j < x.size(); ++j)
      near = std::abs(x[j] - p[j]) <= 0.05 * (b.upper[j] - b.lower[j]);
    if (near) return true;
  }
  return false;
}

// The way back down a chain (auto, maps with basins; docs/fitting.md,
// "Back down the thresholds"): whether the threshold above ended far from
// every minimum this threshold's fit found. The forward chain hands each
// threshold the minima below it only; a basin that opens at a higher
// threshold first reaches the lower ones this way.
bool EndedElsewhereAbove(const ClassificationFitOptions& o, const OneFit& above, const OneFit& here) {
  return !above.calibrator.params.empty() && !NearAny(above.calibrator.params, here.minima, BoundsFor(o));
}

// Then one more solve here (on `slice`) from the optimum above ("above"),
// kept when it is lower by more than auto's agreement.
void ReviseFromAbove(const ClassificationFitOptions& o, const ConfidenceSlice& slice, const OneFit& above,
                     OneFit* here) {
  const std::vector<double>& from = above.calibrator.params;
  const Bounds bounds = BoundsFor(o);
  const std::unique_ptr<Objective> objective = MakeConfidenceObjective(o.method, o.loss, slice, o.gamma);
  FitResult r;
  try {
    r = BoxNewton(*objective, bounds, from, o.multi_start.local);
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kFitFailed) throw;
    return;
  }
  FitRecord& rec = here->record;
  const double best = rec.objective_value;
  const bool lower = r.value < best - o.multi_start.agreement * std::max(1.0, std::abs(best));
  rec.evaluations += r.evaluations;
  rec.generations += r.generations;
  rec.seconds += r.seconds;
  if (lower) {
    for (StartRecord& s : rec.starts) s.kept = false;
    here->calibrator.params = r.x;
    rec.objective_value = r.value;
    rec.converged = r.converged;
    rec.message += "; then from the threshold above's optimum, lower: kept";
  }
  rec.starts.push_back({"", "above", r.value, r.evaluations, r.converged, lower});
}

}  // namespace

namespace {

// The angle search (direction_search.hpp): the chosen route over the angle
// of the weights, its best angle written as the canonical point, and the
// constant map (both weights 0) scored once where the box holds it, so that
// the minimum is the box's.
FitResult FitOverAngle(const ClassificationFitOptions& o, const Objective& objective,
                       const fit_internal::DirectionSpace& space, const std::vector<double>& start,
                       std::uint64_t seed) {
  const fit_internal::DirectionObjective over_angle(objective, space);
  const Bounds range{{space.theta_lo}, {space.theta_hi}};
  FitResult r;
  if (o.fitter == Fitter::kDe) {
    DeOptions de = o.de;
    de.seed = seed;
    r = DifferentialEvolution(over_angle, range, de);
  } else {
    NloptOptions nl = o.nlopt;
    nl.seed = seed;
    r = NloptSearch(over_angle, range, {fit_internal::AngleOf(space, start)}, nl);
  }
  const double theta = r.x.at(0);
  const fit_internal::Parameters best = fit_internal::Representative(space, theta);
  r.x.assign(best.begin(), best.begin() + space.dimension);
  std::ostringstream note;
  note.precision(17);
  note << "; angle search, theta = " << theta;
  if (space.holds_origin) {
    const fit_internal::Parameters origin = fit_internal::Origin(space);
    const double v = objective.Value(origin.data());
    ++r.evaluations;
    if (v < r.value) {
      r.x.assign(origin.begin(), origin.begin() + space.dimension);
      r.value = v;
      note << "; the constant map (both weights 0) scored lower and is kept";
    }
  }
  r.message += note.str();
  return r;
}

}  // namespace

// The auto route: Newton from the starts of a smooth map; a non-smooth one
// (DA-IR) searched by DE, as --fitter de searches it (docs/fitting.md: the
// fastest search measured that reaches DE's optimum is DE itself).
FitResult FitAuto(const ClassificationFitOptions& o, const ConfidenceSlice& slice, std::uint64_t seed,
                  const std::vector<std::vector<double>>& warm, const std::vector<double>& naive_from) {
  const Bounds bounds = BoundsFor(o);
  const std::vector<double> start = IdentityParameters(o.method);
  std::unique_ptr<Objective> objective = MakeConfidenceObjective(o.method, o.loss, slice, o.gamma);
  if (!IsSmooth(o.method)) {
    ClassificationFitOptions de = o;
    de.fitter = Fitter::kDe;
    FitResult r = FitConfidenceMap(de, slice, seed);
    r.fitter = "auto";
    r.message = "de (DA-IR's search under auto): " + r.message;
    return r;
  }
  const maps::MethodTraits& t = maps::TraitsOf(o.method);
  std::vector<bool> gains;
  for (int j = 0; j < t.num_params; ++j) gains.push_back(t.params[static_cast<size_t>(j)].density_gain);
  return AutoSmoothFit(*objective, bounds, start, gains, warm, slice.size(), NllHasOneBasin(o), o.multi_start,
                       naive_from);
}

FitResult FitConfidenceMap(const ClassificationFitOptions& o, const ConfidenceSlice& slice,
                           std::uint64_t seed, const std::vector<std::vector<double>>& warm,
                           const std::vector<double>& naive_from) {
  if (o.fitter == Fitter::kAuto) return FitAuto(o, slice, seed, warm, naive_from);
  const Bounds bounds = BoundsFor(o);
  const std::vector<double> start = IdentityParameters(o.method);
  std::unique_ptr<Objective> objective = MakeConfidenceObjective(o.method, o.loss, slice, o.gamma);
  if (o.feature_search == FeatureSearch::kAngle && o.fitter != Fitter::kCeres) {
    if (const auto space = fit_internal::DirectionSpaceOf(maps::TraitsOf(o.method), bounds))
      return FitOverAngle(o, *objective, *space, start, seed);
  }
  switch (o.fitter) {
    case Fitter::kDe: {
      DeOptions de = o.de;
      de.seed = seed;
      PolishFunction polish;
      // Two starts: with scipy's loose default tol DE can stop while its
      // best member sits in a corner basin of the saturating density gain.
      if (o.de.polish && IsSmooth(o.method)) {
        polish = fit_internal::TwoStartPolish(
            [&](const std::vector<double>& x0) {
              return CeresRefineConfidence(o.method, o.loss, slice, o.gamma, bounds, x0, o.ceres);
            },
            start);
      }
      return DifferentialEvolution(*objective, bounds, de, polish);
    }
    case Fitter::kNlopt: {
      NloptOptions nl = o.nlopt;
      nl.seed = seed;
      return NloptSearch(*objective, bounds, start, nl);
    }
    case Fitter::kCeres:
      return CeresRefineConfidence(o.method, o.loss, slice, o.gamma, bounds, start, o.ceres);
    case Fitter::kAuto:
      break;  // FitAuto, above
  }
  return {};
}

std::string_view FeatureSearchName(FeatureSearch s) {
  return s == FeatureSearch::kAngle ? "angle" : "full";
}

bool HasAngleSearch(ClsMethod method) {
  return fit_internal::DirectionSpaceOf(maps::TraitsOf(method), DefaultClassificationBounds(method))
      .has_value();
}

std::string_view FitterName(Fitter f) {
  for (const auto& [fitter, name] : kFitterNames)
    if (fitter == f) return name;
  return "?";
}

Bounds DefaultClassificationBounds(ClsMethod method) {
  const maps::MethodTraits& t = maps::TraitsOf(method);
  Bounds b;
  for (int j = 0; j < t.num_params; ++j) {
    b.lower.push_back(t.params[static_cast<size_t>(j)].lower);
    b.upper.push_back(t.params[static_cast<size_t>(j)].upper);
  }
  return b;
}

std::vector<double> IdentityParameters(ClsMethod method) {
  const maps::MethodTraits& t = maps::TraitsOf(method);
  std::vector<double> start;
  for (int j = 0; j < t.num_params; ++j) start.push_back(t.params[static_cast<size_t>(j)].start);
  return start;
}

bool ClassificationFitOptions::IsValid(std::string* error) const {
  if (!maps::IsAdmissibleGain(gamma)) {
    *error = std::string("gamma must lie in ") + maps::kGainRangeText + " so that phi stays positive";
    return false;
  }
  // The ranges of the settings table (fit_settings.hpp), the same the
  // command line and Python check.
  if (!InSettingRange("min-class-samples", min_class_samples, "min_class_samples", error) ||
      !InSettingRange("hb-bins", hb_bins, "hb_bins", error))
    return false;
  const maps::MethodTraits& t = maps::TraitsOf(method);
  if (fitter == Fitter::kCeres && t.kind != maps::FitKind::kSmooth && t.num_params > 0) {
    *error = std::string(ClsMethodName(method)) +
             " is not smooth in its parameters: fit it with de or nlopt, not ceres";
    return false;
  }
  const auto& names = ParameterNames(method);
  for (const auto& [name, range] : bounds) {
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      *error = "bounds name '" + name + "', which is not a parameter of " +
               std::string(ClsMethodName(method));
      return false;
    }
    if (!(range.first < range.second) || !std::isfinite(range.first) || !std::isfinite(range.second)) {
      *error = "bounds of '" + name + "' need finite lower < upper";
      return false;
    }
    const maps::Domain domain =
        t.params[static_cast<size_t>(maps::ParameterIndex(method, name))].domain;
    if (domain == maps::Domain::kPositive && !(range.first > 0.0)) {
      *error = "bounds of '" + name + "' need lower > 0: the parameter is positive";
      return false;
    }
    if (domain == maps::Domain::kNonNegative && !(range.first >= 0.0)) {
      *error = "bounds of '" + name + "' need lower >= 0: the parameter is non-negative";
      return false;
    }
  }
  return de.IsValid(error) && nlopt.IsValid(error) && ceres.IsValid(error) &&
         multi_start.IsValid(error);
}

Artefact FitClassificationArtefact(const Detections& d, const std::vector<Eigen::Index>& rows,
                                   const ClassificationFitOptions& options,
                                   const ArtefactInput& input) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(why);
  fit_internal::LoadCeresIfUsed(options.fitter, options.de, IsSmooth(options.method));
  if (IsDensityAware(options.method) && !d.density && !d.z_dens) {
    ThrowInvalidData(input.path + ": " + std::string(ClsMethodName(options.method)) +
                     " needs the dataset /detections/density (or z_dens); the file has neither");
  }
  Artefact a;
  a.calib_version = std::string(Version());
  a.method = options.method;
  a.scope = options.scope;
  a.gamma = options.gamma;
  a.class_names = d.class_names;
  a.input = input;
  fit_internal::RecordDensityModel(d, &a);
  const std::vector<double> grid =
      options.thresholds.empty() ? DefaultThresholds() : options.thresholds;
  const Settings settings = SettingsOf(options, BoundsFor(options));
  // Every (threshold, global or class) fit is a task of its own, seeded by
  // its (threshold, label) alone; results go to their own slots and are
  // assembled in canonical order, so the artefact is the same at any thread
  // count (docs/choices.md, "Scheduling").
  std::vector<fit_internal::ThresholdPlan> plans = fit_internal::PlanGrid(
      grid.size(), options.parallel_thresholds, input.path,
      [&](size_t k) { return FitThreshold(d, rows, options, grid[k]); });
  const bool reuse_global = options.scope == Scope::kClasswise && options.global_fits != nullptr &&
                            fit_internal::CanReuseGlobal(*options.global_fits, a, plans, settings,
                                                         options.seed);
  const std::vector<fit_internal::GridTask> tasks = fit_internal::GridTasks(plans, 0, reuse_global);
  std::vector<OneFit> results(tasks.size());
  auto fit = [&](size_t i, const size_t* previous) {
    const fit_internal::GridTask& task = tasks[i];
    const fit_internal::FitRows& g = plans[task.threshold].groups[task.group];
    const OneFit none;
    const OneFit& before = previous != nullptr ? results[*previous] : none;
    results[i] = FitOne(options, Gather(d, g.rows, g.z), fit_internal::DeriveFitSeed(options.seed, task.threshold, g.label),
                        settings, before.minima, before.naive);
  };
  const auto cost = [&](std::int64_t n) { return ExpectedFitSeconds(options, n); };
  // auto starts each fit from the previous threshold's optimum of its
  // group: each group's thresholds run in order (docs/fitting.md).
  if (options.fitter == Fitter::kAuto && IsSmooth(options.method)) {
    auto revisit = [&](size_t i, size_t above) {
      if (!EndedElsewhereAbove(options, results[above], results[i])) return;
      const fit_internal::FitRows& g = plans[tasks[i].threshold].groups[tasks[i].group];
      ReviseFromAbove(options, Gather(d, g.rows, g.z), results[above], &results[i]);
    };
    fit_internal::RunGridChains(fit_internal::ThresholdChains(tasks, plans), tasks, plans, cost,
                                options.parallel_thresholds, input.path, fit,
                                NllHasOneBasin(options) ? std::function<void(size_t, size_t)>() : revisit);
  } else {
    fit_internal::RunGridTasks(tasks, plans, cost, options.parallel_thresholds, input.path,
                               [&](size_t i) { fit(i, nullptr); });
  }
  for (size_t i = 0; i < tasks.size(); ++i) {
    fit_internal::ThresholdPlan& plan = plans[tasks[i].threshold];
    fit_internal::PlaceFit(plan.groups[tasks[i].group].label, std::move(results[i].calibrator),
                           std::move(results[i].record), &plan.fit);
  }
  if (reuse_global) fit_internal::PlaceReusedGlobal(*options.global_fits, &plans);
  a.fits.reserve(grid.size());
  for (fit_internal::ThresholdPlan& plan : plans) {
    if (options.scope == Scope::kClasswise) {
      fit_internal::FinishClasswise(&plan.fit);
      plan.fit.fit.message = "class-wise: totals over the global and per-class fits; objective is the "
                             "detection-weighted mean over the classes fitted";
    }
    a.fits.push_back(std::move(plan.fit));
  }
  return a;
}

}  // namespace calib
