#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/fit_settings.hpp"


#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_cost.hpp"
#include "calib/grid.hpp"
#include "calib/math.hpp"
#include "calib/version.hpp"
#include "fit_common.hpp"
#include "mca_search.hpp"

namespace calib {
using fit_internal::AddAutoMcaSettings;
using fit_internal::FitAutoMca;
namespace {

double Median(const Eigen::ArrayXd& a) {
  std::vector<double> v(a.data(), a.data() + a.size());
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

Settings SettingsOf(const RegressionFitOptions& o) {
  Settings s;
  s["gamma"] = o.gamma;
  s["min_class_samples"] = static_cast<std::int64_t>(o.min_class_samples);
  s["base_seed"] = o.seed;
  s["bounds"] = std::string("scaled by the data: docs/fitting.md");
  if (o.loss == VarianceLoss::kMca)
    s["mca_variant"] = std::string(o.mca_variant == McaVariant::kDesign ? "design" : "uncertainty-toolbox");
  fit_internal::AddRouteSettings(o.fitter, o.de, o.nlopt, o.ceres, o.multi_start,
                                 o.loss == VarianceLoss::kGaussianNll, &s);
  if (o.fitter == Fitter::kAuto && o.loss == VarianceLoss::kMca) AddAutoMcaSettings(o, &s);
  return s;
}

// Output k (x y z l w h yaw) of the true positives `tps` with their z.
VarianceSlice Gather(const Detections& d, const std::vector<Eigen::Index>& tps,
                     const std::vector<double>& z, int k) {
  VarianceSlice s;
  const auto n = static_cast<Eigen::Index>(tps.size());
  s.yaw = k == kYawColumn;
  s.v.resize(n);
  s.ego_dist.resize(n);
  s.z.resize(n);
  s.residual.resize(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index i = tps[static_cast<size_t>(j)];
    s.v(j) = (*d.var)(i, k);
    s.ego_dist(j) = d.ego_dist ? (*d.ego_dist)(i) : 0.0;
    s.z(j) = z[static_cast<size_t>(j)];
    const double r = (*d.gt)(i, k) - (*d.mean)(i, k);
    s.residual(j) = s.yaw ? math::WrapAngle(r) : r;
  }
  return s;
}

// The group's rows (and their z) in DensityOrder, the order the MCA
// objective of a density-aware map keeps its rows in, set once here for the
// seven outputs instead of by each one's objective. The objective's counts
// do not depend on the rows' order, nor do the bounds (medians): the same
// bits.
void PutInDensityOrder(fit_internal::FitRows* g) {
  const std::vector<Eigen::Index> order =
      DensityOrder(g->z.data(), static_cast<Eigen::Index>(g->z.size()));
  std::vector<Eigen::Index> rows(order.size());
  std::vector<double> z(order.size());
  for (size_t j = 0; j < order.size(); ++j) {
    rows[j] = g->rows[static_cast<size_t>(order[j])];
    z[j] = g->z[static_cast<size_t>(order[j])];
  }
  g->rows = std::move(rows);
  g->z = std::move(z);
}

// One output's fit, seeded by (threshold k, label, output j) alone.
FitResult FitOutput(const RegressionFitOptions& o, const VarianceSlice& slice, size_t k, int label, int j,
                    const std::vector<std::vector<double>>& warm) {
  FitResult r = FitVarianceMap(o, slice, fit_internal::DeriveFitSeed(o.seed, k, label, j), warm);
  if (!std::isfinite(r.value)) {
    throw Error(ErrorCode::kFitFailed, std::string(RegMethodName(o.method)) + " output " +
                                           std::string(kOutputNames[j]) +
                                           ": the fit reached no finite objective value");
  }
  return r;
}

struct OneFit {
  RegressionCalibrator calibrator;
  FitRecord record;
};

// The calibrator and record of one (threshold, class) from its seven
// outputs' fits, in output order.
OneFit CombineOutputs(const RegressionFitOptions& o, const FitResult* outputs, size_t k, int label,
                      const Settings& settings) {
  OneFit out;
  out.calibrator.method = o.method;
  out.calibrator.gamma = o.gamma;
  FitRecord& rec = out.record;
  rec.objective = std::string(VarianceLossName(o.loss));
  rec.settings = settings;
  rec.seed = fit_internal::DeriveFitSeed(o.seed, k, label, -1);
  rec.converged = true;
  double total = 0.0;
  std::string fitter;
  for (int j = 0; j < kBoxDims; ++j) {
    const FitResult& r = outputs[j];
    out.calibrator.params[static_cast<size_t>(j)] = r.x;
    rec.evaluations += r.evaluations;
    rec.generations += r.generations;
    rec.converged = rec.converged && r.converged;
    rec.seconds += r.seconds;
    rec.output_values.push_back(r.value);
    total += r.value;
    fitter = r.fitter;
    for (StartRecord start : r.starts) {
      start.output = std::string(kOutputNames[j]);
      rec.starts.push_back(std::move(start));
    }
  }
  rec.fitter = fitter;
  rec.objective_value = total / kBoxDims;
  rec.message = "seven outputs fitted separately; objective is their mean, per output in outputs";
  return out;
}

// What the fits of threshold t use: its true positives and their z, all
// (the global fits) and, class-wise, per class. The fits themselves run as
// tasks of FitRegressionArtefact.
fit_internal::ThresholdPlan FitThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                         const RegressionFitOptions& o, double t) {
  fit_internal::ThresholdPlan plan;
  ThresholdFit& fit = plan.fit;
  fit.threshold = t;
  const std::vector<Eigen::Index> selected = fit_internal::RowsAtThreshold(d, rows, t);
  // Density statistics come from all calibration detections at the
  // threshold; the fit itself uses the true positives among them.
  const std::vector<double> z_selected = IsDensityAware(o.method)
                                             ? fit_internal::StandardiseDensity(d, selected, &fit)
                                             : std::vector<double>(selected.size(), 0.0);
  fit_internal::FitRows all;
  for (size_t j = 0; j < selected.size(); ++j) {
    if (!d.matched(selected[j])) continue;
    all.rows.push_back(selected[j]);
    all.z.push_back(z_selected[j]);
  }
  if (all.rows.empty()) {
    std::ostringstream msg;
    msg << "no calibration true positive has sigmoid(logit) >= " << t
        << "; lower the threshold grid (--thresholds) or use a larger calibration part";
    throw Error(ErrorCode::kFitFailed, msg.str());
  }
  fit.n = static_cast<std::int64_t>(all.rows.size());
  plan.groups.push_back(std::move(all));
  if (o.scope == Scope::kClasswise) {
    const fit_internal::FitRows global = plan.groups.front();
    fit_internal::SplitByClass(d, global, o.min_class_samples, &plan);
  }
  return plan;
}

}  // namespace

namespace {

// A bound or start scaled by the slice (BoundScale): value v_med, or
// value v_med / d_med, multiplied in that order.
double Scaled(double value, maps::BoundScale scale, const VarianceSlice& slice) {
  switch (scale) {
    case maps::BoundScale::kFixed: return value;
    case maps::BoundScale::kMedianOutput: return value * Median(slice.v);
    case maps::BoundScale::kMedianOutputPerDistance:
      return value * Median(slice.v) / std::max(Median(slice.ego_dist), 1e-6);
  }
  return value;
}

}  // namespace

Bounds VarianceBounds(RegMethod method, const VarianceSlice& slice) {
  const maps::MethodTraits& t = maps::TraitsOf(method);
  Bounds b;
  for (int j = 0; j < t.num_params; ++j) {
    const maps::ParameterTraits& p = t.params[static_cast<size_t>(j)];
    b.lower.push_back(Scaled(p.lower, p.scale, slice));
    b.upper.push_back(Scaled(p.upper, p.scale, slice));
  }
  return b;
}

std::vector<double> VarianceStart(RegMethod method, const VarianceSlice& slice) {
  const maps::MethodTraits& t = maps::TraitsOf(method);
  std::vector<double> start;
  for (int j = 0; j < t.num_params; ++j) {
    const maps::ParameterTraits& p = t.params[static_cast<size_t>(j)];
    start.push_back(Scaled(p.start, p.scale, slice));
  }
  return start;
}

FitResult FitVarianceMap(const RegressionFitOptions& o, const VarianceSlice& slice,
                         std::uint64_t seed, const std::vector<std::vector<double>>& warm) {
  const Bounds bounds = VarianceBounds(o.method, slice);
  const std::vector<double> start = VarianceStart(o.method, slice);
  const auto objective = MakeVarianceObjective(o.method, o.loss, slice, o.gamma, o.mca_variant);
  switch (o.fitter) {
    case Fitter::kAuto: {
      if (o.loss == VarianceLoss::kMca) return FitAutoMca(o, slice, *objective, bounds, start, seed, warm);
      const maps::MethodTraits& t = maps::TraitsOf(o.method);
      std::vector<bool> gains;
      for (int j = 0; j < t.num_params; ++j) gains.push_back(t.params[static_cast<size_t>(j)].density_gain);
      return AutoSmoothFit(*objective, bounds, start, gains, warm, slice.size(), /*one_basin=*/false, o.multi_start);
    }
    case Fitter::kDe: {
      DeOptions de = o.de;
      de.seed = seed;
      PolishFunction polish;
      if (o.loss == VarianceLoss::kGaussianNll && o.de.polish) {
        polish = fit_internal::TwoStartPolish(
            [&](const std::vector<double>& x0) {
              return CeresRefineVariance(o.method, slice, o.gamma, bounds, x0, o.ceres);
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
      return CeresRefineVariance(o.method, slice, o.gamma, bounds, start, o.ceres);
  }
  return {};
}

bool RegressionFitOptions::IsValid(std::string* error) const {
  if (!maps::IsAdmissibleGain(gamma)) {
    *error = std::string("gamma must lie in ") + maps::kGainRangeText + " so that phi stays positive";
    return false;
  }
  if (!InSettingRange("min-class-samples", min_class_samples, "min_class_samples", error)) return false;
  if (fitter == Fitter::kCeres && loss == VarianceLoss::kMca) {
    *error = "the MCA objective is not smooth: fit it with de or nlopt, or use "
             "--objective gaussian-nll with ceres";
    return false;
  }
  return de.IsValid(error) && nlopt.IsValid(error) && ceres.IsValid(error) &&
         multi_start.IsValid(error);
}

Artefact FitRegressionArtefact(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const RegressionFitOptions& options, const ArtefactInput& input) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(why);
  fit_internal::LoadCeresIfUsed(options.fitter, options.de,
                                options.loss == VarianceLoss::kGaussianNll);
  if (!d.has_boxes()) ThrowInvalidData(input.path + ": regression fits " + DescribeMissingBoxes(d));
  const maps::MethodTraits& t = maps::TraitsOf(options.method);
  if (t.uses_ego_distance && !d.ego_dist) {
    ThrowInvalidData(input.path + ": " + t.name +
                     " needs the dataset /detections/ego_dist; the file has none");
  }
  if (t.density_aware && !d.density && !d.z_dens) {
    ThrowInvalidData(input.path + ": " + t.name +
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
  const std::vector<double> grid = options.thresholds.empty() ? DefaultThresholds() : options.thresholds;
  const Settings settings = SettingsOf(options);
  // Every (threshold, global or class, output) fit is a task of its own,
  // seeded by its (threshold, label, output) alone; results go to their own
  // slots and are assembled in canonical order, so the artefact is the same
  // at any thread count (docs/choices.md, "Scheduling").
  std::vector<fit_internal::ThresholdPlan> plans = fit_internal::PlanGrid(
      grid.size(), options.parallel_thresholds, input.path,
      [&](size_t k) { return FitThreshold(d, rows, options, grid[k]); });
  if (options.loss == VarianceLoss::kMca && t.density_aware)
    for (fit_internal::ThresholdPlan& plan : plans)
      for (fit_internal::FitRows& g : plan.groups) PutInDensityOrder(&g);
  const bool reuse_global = options.scope == Scope::kClasswise && options.global_fits != nullptr &&
                            fit_internal::CanReuseGlobal(*options.global_fits, a, plans, settings,
                                                         options.seed);
  const std::vector<fit_internal::GridTask> tasks =
      fit_internal::GridTasks(plans, kBoxDims, reuse_global);
  std::vector<FitResult> results(tasks.size());
  auto fit = [&](size_t i, const size_t* previous) {
    const fit_internal::GridTask& task = tasks[i];
    const fit_internal::FitRows& g = plans[task.threshold].groups[task.group];
    results[i] = FitOutput(options, Gather(d, g.rows, g.z, task.output), task.threshold, g.label,
                           task.output, previous != nullptr ? results[*previous].minima : std::vector<std::vector<double>>{});
  };
  const auto cost = [&](std::int64_t n) { return ExpectedFitSeconds(options, n); };
  // auto starts each output's Gaussian-NLL fit from the previous threshold's
  // minima of its group and output: those run in threshold order
  // (docs/fitting.md). Its MCA searches start from no previous fit.
  if (options.fitter == Fitter::kAuto && options.loss == VarianceLoss::kGaussianNll) {
    fit_internal::RunGridChains(fit_internal::ThresholdChains(tasks, plans), tasks, plans, cost,
                                options.parallel_thresholds, input.path, fit);
  } else {
    fit_internal::RunGridTasks(tasks, plans, cost, options.parallel_thresholds, input.path,
                               [&](size_t i) { fit(i, nullptr); });
  }
  // GridTasks lists the seven outputs of a (threshold, group) together.
  for (size_t i = 0; i < tasks.size(); i += kBoxDims) {
    fit_internal::ThresholdPlan& plan = plans[tasks[i].threshold];
    const int label = plan.groups[tasks[i].group].label;
    OneFit one = CombineOutputs(options, &results[i], tasks[i].threshold, label, settings);
    fit_internal::PlaceFit(label, std::move(one.calibrator), std::move(one.record), &plan.fit);
  }
  if (reuse_global) fit_internal::PlaceReusedGlobal(*options.global_fits, &plans);
  a.fits.reserve(grid.size());
  for (fit_internal::ThresholdPlan& plan : plans) {
    if (options.scope == Scope::kClasswise) {
      fit_internal::FinishClasswise(&plan.fit);
      plan.fit.fit.output_values.clear();
      plan.fit.fit.message = "class-wise: totals over the global and per-class fits; objective is the "
                             "true-positive-weighted mean over the classes fitted";
    }
    a.fits.push_back(std::move(plan.fit));
  }
  return a;
}

}  // namespace calib
