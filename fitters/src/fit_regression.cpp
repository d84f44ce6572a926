#include "calib/fitters/fit_regression.hpp"


#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "calib/error.hpp"
#include "calib/grid.hpp"
#include "calib/math.hpp"
#include "calib/version.hpp"
#include "fit_common.hpp"

namespace calib {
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
  fit_internal::AddRouteSettings(o.fitter, o.de, o.nlopt, o.ceres, o.loss == VarianceLoss::kGaussianNll, &s);
  return s;
}

struct SliceSet {
  std::array<VarianceSlice, kBoxDims> outputs;
  std::int64_t n = 0;
};

SliceSet Gather(const Detections& d, const std::vector<Eigen::Index>& tps,
                const std::vector<double>& z) {
  SliceSet set;
  const auto n = static_cast<Eigen::Index>(tps.size());
  set.n = n;
  for (int k = 0; k < kBoxDims; ++k) {
    VarianceSlice& s = set.outputs[static_cast<size_t>(k)];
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
  }
  return set;
}

struct OneFit {
  RegressionCalibrator calibrator;
  FitRecord record;
};

OneFit FitAllOutputs(const RegressionFitOptions& o, const SliceSet& set, size_t k, int label,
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
    const FitResult r = FitVarianceMap(o, set.outputs[static_cast<size_t>(j)], fit_internal::DeriveFitSeed(o.seed, k, label, j));
    if (!std::isfinite(r.value)) {
      throw Error(ErrorCode::kFitFailed, std::string(RegMethodName(o.method)) + " output " +
                                             std::string(kOutputNames[j]) +
                                             ": the fit reached no finite objective value");
    }
    out.calibrator.params[static_cast<size_t>(j)] = r.x;
    rec.evaluations += r.evaluations;
    rec.generations += r.generations;
    rec.converged = rec.converged && r.converged;
    rec.seconds += r.seconds;
    rec.output_values.push_back(r.value);
    total += r.value;
    fitter = r.fitter;
  }
  rec.fitter = fitter;
  rec.objective_value = total / kBoxDims;
  rec.message = "seven outputs fitted separately; objective is their mean, per output in outputs";
  return out;
}

ThresholdFit FitThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                          const RegressionFitOptions& o, size_t k, double t, const Settings& settings) {
  ThresholdFit fit;
  fit.threshold = t;
  const std::vector<Eigen::Index> selected = fit_internal::RowsAtThreshold(d, rows, t);
  // Density statistics come from all calibration detections at the
  // threshold; the fit itself uses the true positives among them.
  const std::vector<double> z_selected = IsDensityAware(o.method)
                                             ? fit_internal::StandardiseDensity(d, selected, &fit)
                                             : std::vector<double>(selected.size(), 0.0);
  std::vector<Eigen::Index> tps;
  std::vector<double> z;
  for (size_t j = 0; j < selected.size(); ++j) {
    if (!d.matched(selected[j])) continue;
    tps.push_back(selected[j]);
    z.push_back(z_selected[j]);
  }
  if (tps.empty()) {
    std::ostringstream msg;
    msg << "no calibration true positive has sigmoid(logit) >= " << t
        << "; lower the threshold grid (--thresholds) or use a larger calibration part";
    throw Error(ErrorCode::kFitFailed, msg.str());
  }
  fit.n = static_cast<std::int64_t>(tps.size());
  const SliceSet all = Gather(d, tps, z);
  OneFit global = FitAllOutputs(o, all, k, -1, settings);
  fit.global = global.calibrator;
  fit.fit = global.record;
  if (o.scope == Scope::kClasswise) {
    fit_internal::FitClasses(
        d, tps, z, o.min_class_samples, [&](ClassFit* cf) { cf->set = fit.global; },
        [&](int c, const std::vector<Eigen::Index>& class_tps, const std::vector<double>& class_z,
            ClassFit* cf) {
          OneFit one = FitAllOutputs(o, Gather(d, class_tps, class_z), k, c, settings);
          cf->set = one.calibrator;
          return one.record;
        },
        &fit);
    fit.fit.output_values.clear();
    fit.fit.message = "class-wise: totals over the global and per-class fits; objective is the "
                      "true-positive-weighted mean over the classes fitted";
  }
  return fit;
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
                         std::uint64_t seed) {
  const Bounds bounds = VarianceBounds(o.method, slice);
  const std::vector<double> start = VarianceStart(o.method, slice);
  const auto objective = MakeVarianceObjective(o.method, o.loss, slice, o.gamma, o.mca_variant);
  switch (o.fitter) {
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
  if (!(gamma >= 0.0 && gamma < 1.0)) {
    *error = "gamma must lie in [0, 1) so that phi stays positive";
    return false;
  }
  if (min_class_samples < 1) {
    *error = "min_class_samples must be >= 1";
    return false;
  }
  if (fitter == Fitter::kCeres && loss == VarianceLoss::kMca) {
    *error = "the MCA objective is not smooth: fit it with de or nlopt, or use "
             "--objective gaussian-nll with ceres";
    return false;
  }
  return de.IsValid(error) && nlopt.IsValid(error) && ceres.IsValid(error);
}

Artefact FitRegressionArtefact(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const RegressionFitOptions& options, const ArtefactInput& input) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(why);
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
  const std::vector<double> grid = options.thresholds.empty() ? DefaultThresholds() : options.thresholds;
  const Settings settings = SettingsOf(options);
  a.fits.resize(grid.size());
  auto fit_one = [&](size_t k) { a.fits[k] = FitThreshold(d, rows, options, k, grid[k], settings); };
  fit_internal::FitEachThreshold(grid.size(), options.parallel_thresholds, input.path, fit_one);
  return a;
}

}  // namespace calib
