#include "mca_search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "calib/fitters/mca_scale_search.hpp"
#include "calib/kernels/kernels.hpp"
#include "fit_common.hpp"

namespace calib::fit_internal {
namespace {

// The squared standardised residuals of the slice's rows at p: r^2 / w, or
// r^2 w for a concentration (the kernels' pass, as the objective computes
// them).
std::vector<double> SquaredResiduals(RegMethod method, const VarianceSlice& s, const double* p, double gamma) {
  const kernels::VarianceColumns rows{s.v.data(), s.ego_dist.data(), s.z.data(), s.residual.data(),
                                      static_cast<std::size_t>(s.size()), s.yaw};
  std::vector<double> out(rows.n);
  kernels::ActiveKernels().standardised_residuals[static_cast<std::size_t>(method)](rows, 0, rows.n, gamma, p,
                                                                                    out.data());
  for (double& x : out) x *= x;
  return out;
}

void ScaleOutput(RegMethod method, double* p, double f) {
  maps::VisitMap(method, [&](auto tag) { decltype(tag)::type::ScaleOutput(p, f); });
}

// The factors f > 0 for which the map's ScaleOutput(p, f) stays within the
// bounds: each parameter that the scale multiplies (or divides) confines f.
std::pair<double, double> FactorRange(RegMethod method, const std::vector<double>& p, const Bounds& b) {
  std::vector<double> doubled = p;
  ScaleOutput(method, doubled.data(), 2.0);
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  for (size_t j = 0; j < p.size(); ++j) {
    if (p[j] == 0.0 || doubled[j] == p[j]) continue;
    double f0, f1;
    if (doubled[j] == 2.0 * p[j]) {  // p_j f in [lower, upper]
      f0 = b.lower[j] / p[j];
      f1 = b.upper[j] / p[j];
    } else {  // p_j / f in [lower, upper]
      f0 = p[j] / b.upper[j];
      f1 = b.lower[j] > 0.0 ? p[j] / b.lower[j] : std::numeric_limits<double>::infinity();
    }
    lo = std::max(lo, std::min(f0, f1));
    hi = std::min(hi, std::max(f0, f1));
  }
  return {std::max(lo, 1e-300), hi};
}

struct ScaledPoint {
  std::vector<double> x;
  double value = 0.0;
  std::int64_t breakpoints = 0;
};

// The best point on the line of output scales through p (p itself where no
// factor does better): BestOutputScale over the factors the bounds admit,
// its point scored by the objective itself.
ScaledPoint BestOnScaleLine(const RegressionFitOptions& o, const VarianceSlice& slice, const Objective& objective,
                            const Bounds& bounds, const std::vector<double>& p, double value_at_p) {
  ScaledPoint out{p, value_at_p, 0};
  const auto [lo, hi] = FactorRange(o.method, p, bounds);
  if (!(lo < hi)) return out;
  const std::vector<double> squared = SquaredResiduals(o.method, slice, p.data(), o.gamma);
  const OutputScale best = BestOutputScale(squared, slice.yaw, lo, hi, o.mca_variant);
  out.breakpoints = best.breakpoints;
  std::vector<double> x = p;
  ScaleOutput(o.method, x.data(), best.factor);
  for (size_t j = 0; j < x.size(); ++j) x[j] = std::clamp(x[j], bounds.lower[j], bounds.upper[j]);
  const double value = objective.Value(x.data());
  if (value < out.value) {
    out.x = std::move(x);
    out.value = value;
  }
  return out;
}

}  // namespace

FitResult FitAutoMca(const RegressionFitOptions& o, const VarianceSlice& slice, const Objective& objective,
                     const Bounds& bounds, const std::vector<double>& start, std::uint64_t seed,
                     const std::vector<std::vector<double>>& /*warm*/) {
  const auto t0 = std::chrono::steady_clock::now();
  FitResult r;
  std::string from;
  if (maps::TraitsOf(o.method).num_params == 1) {
    // One parameter, and it is the output's scale: the search is exact.
    r.x = start;
    r.value = objective.Value(start.data());
    r.evaluations = 1;
    r.converged = true;
    from = "identity";
  } else {
    DeOptions de = o.de;
    de.seed = seed;
    r = DifferentialEvolution(objective, bounds, de);
    from = "de";
  }
  const ScaledPoint best = BestOnScaleLine(o, slice, objective, bounds, r.x, r.value);
  std::ostringstream msg;
  msg << from << (from == "de" ? " (" + r.message + ")" : std::string()) << ", then the exact search over "
      << "the output's scale (" << best.breakpoints << " breakpoints swept)";
  r.starts = {{"", from, best.value, r.evaluations + 1, r.converged, true}};
  r.x = best.x;
  r.value = best.value;
  r.evaluations += 1;
  r.fitter = "auto";
  r.message = msg.str();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void AddAutoMcaSettings(const RegressionFitOptions& o, Settings* s) {
  (*s)["search"] = std::string(maps::TraitsOf(o.method).num_params == 1 ? "exact scale"
                                                                         : "de, then the exact scale");
  if (maps::TraitsOf(o.method).num_params > 1)
    AddRouteSettings(Fitter::kDe, o.de, o.nlopt, o.ceres, o.multi_start, false, s);
}

}  // namespace calib::fit_internal
