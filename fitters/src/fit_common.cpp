#include "fit_common.hpp"

#include <algorithm>
#include <limits>
#include <map>
#include <variant>

#include "calib/error.hpp"
#include "calib/fitters/schedule.hpp"
#include "calib/math.hpp"
#include "calib/z_source.hpp"
#include "calib/kernels/kernels.hpp"
#include "ceres_module.hpp"

namespace calib::fit_internal {

std::uint64_t DeriveFitSeed(std::uint64_t seed, size_t threshold_index, int label, int output) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (threshold_index + 1) +
                    0xbf58476d1ce4e5b9ULL * static_cast<std::uint64_t>(label + 2) +
                    0x94d049bb133111ebULL * static_cast<std::uint64_t>(output + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void AddRouteSettings(Fitter fitter, const DeOptions& de, const NloptOptions& nlopt,
                      const CeresOptions& ceres, const MultiStartOptions& multi_start, bool smooth,
                      Settings* s) {
  // The objective passes' instruction set: their sums differ in the last
  // bits between sets (docs/choices.md), so the record says which ran.
  (*s)["simd"] = std::string(kernels::ActiveKernels().isa);
  switch (fitter) {
    case Fitter::kDe:
      (*s)["strategy"] = std::string(DeStrategyName(de.strategy));
      (*s)["popsize"] = static_cast<std::int64_t>(de.popsize);
      (*s)["mutation_lo"] = de.mutation_lo;
      (*s)["mutation_hi"] = de.mutation_hi;
      (*s)["recombination"] = de.recombination;
      (*s)["tol"] = de.tol;
      (*s)["atol"] = de.atol;
      (*s)["maxiter"] = static_cast<std::int64_t>(de.maxiter);
      (*s)["init"] = std::string(DeInitName(de.init));
      (*s)["updating"] = std::string(DeUpdatingName(de.updating));
      (*s)["polish"] = std::string(de.polish && smooth ? "ceres" : "none");
      break;
    case Fitter::kNlopt:
      (*s)["algorithm"] = std::string(NloptAlgorithmName(nlopt.algorithm));
      (*s)["max_evaluations"] = static_cast<std::int64_t>(nlopt.max_evaluations);
      (*s)["ftol_rel"] = nlopt.ftol_rel;
      (*s)["xtol_rel"] = nlopt.xtol_rel;
      (*s)["polish"] = std::string(nlopt.polish && smooth ? "LD_LBFGS" : "none");
      break;
    case Fitter::kCeres:
      (*s)["max_iterations"] = static_cast<std::int64_t>(ceres.max_iterations);
      (*s)["function_tolerance"] = ceres.function_tolerance;
      (*s)["gradient_tolerance"] = ceres.gradient_tolerance;
      break;
    case Fitter::kAuto:
      if (!smooth) break;
      (*s)["local"] = std::string("newton");
      (*s)["starts"] = std::string("warm, naive, identity, gain grid, sobol");
      (*s)["grid_below_rows"] = static_cast<std::int64_t>(multi_start.grid_below_rows);
      (*s)["quasi_random_starts"] = static_cast<std::int64_t>(multi_start.quasi_random_starts);
      (*s)["agreement"] = multi_start.agreement;
      (*s)["max_iterations"] = static_cast<std::int64_t>(multi_start.local.max_iterations);
      (*s)["gradient_tolerance"] = multi_start.local.gradient_tolerance;
      break;
  }
}

void LoadCeresIfUsed(Fitter fitter, const DeOptions& de, bool smooth) {
  if (fitter == Fitter::kCeres || (fitter == Fitter::kDe && de.polish && smooth)) {
    ceres_module::LoadSolve();
  }
}

std::vector<Eigen::Index> RowsAtThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                          double t) {
  std::vector<Eigen::Index> selected;
  for (Eigen::Index i : rows)
    if (math::Sigmoid(d.logit(i)) >= t) selected.push_back(i);
  return selected;
}

std::vector<double> StandardiseDensity(const Detections& d, const std::vector<Eigen::Index>& selected,
                                       ThresholdFit* fit) {
  std::vector<double> z(selected.size(), 0.0);
  fit->z_source = ZSourceOf(d);
  const Eigen::ArrayXd& values = *ZSourceValues(d, fit->z_source);
  if (!maps::TraitsOf(fit->z_source).standardised) {
    for (size_t j = 0; j < selected.size(); ++j) z[j] = values(selected[j]);
    return z;
  }
  std::vector<int> labels;
  std::vector<double> q;
  for (Eigen::Index i : selected) {
    labels.push_back(d.label(i));
    q.push_back(values(i));
  }
  fit->density = FitDensityStandardiser(labels, q, d.num_classes());
  for (size_t j = 0; j < selected.size(); ++j) z[j] = fit->density->Z(labels[j], q[j]);
  return z;
}

void RecordDensityModel(const Detections& d, Artefact* a) {
  if (a->DensityAware() && maps::TraitsOf(ZSourceOf(d)).records_model) a->density_model = d.density_model;
}

namespace {

// Runs `body`, prefixing a kFitFailed error with `path`.
void WithPath(const std::string& path, const std::function<void()>& body) {
  try {
    body();
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kFitFailed || path.empty()) throw;
    throw Error(e.code(), path + ": " + e.what());
  }
}

}  // namespace

void SplitByClass(const Detections& d, const FitRows& all, int min_samples, ThresholdPlan* plan) {
  const auto classes = static_cast<size_t>(d.num_classes());
  std::vector<FitRows> by_class(classes);
  for (size_t j = 0; j < all.rows.size(); ++j) {
    FitRows& g = by_class[static_cast<size_t>(d.label(all.rows[j]))];
    g.rows.push_back(all.rows[j]);
    g.z.push_back(all.z[j]);
  }
  plan->fit.classes.resize(classes);
  for (size_t c = 0; c < classes; ++c) {
    ClassFit& cf = plan->fit.classes[c];
    cf.n = static_cast<std::int64_t>(by_class[c].rows.size());
    cf.fallback = cf.n < min_samples;
    if (cf.fallback) continue;
    by_class[c].label = static_cast<int>(c);
    plan->groups.push_back(std::move(by_class[c]));
  }
}

void PlaceFit(int label, ParameterSet set, FitRecord record, ThresholdFit* fit) {
  if (label < 0) {
    fit->global = std::move(set);
    fit->fit = std::move(record);
    return;
  }
  ClassFit& cf = fit->classes[static_cast<size_t>(label)];
  cf.set = std::move(set);
  cf.fit = std::move(record);
}

void FinishClasswise(ThresholdFit* fit) {
  double weighted = 0.0, fitted = 0.0;
  for (ClassFit& cf : fit->classes) {
    if (cf.fallback) {
      cf.set = fit->global;
      continue;
    }
    const FitRecord& record = *cf.fit;
    fit->fit.evaluations += record.evaluations;
    fit->fit.generations += record.generations;
    fit->fit.seconds += record.seconds;
    fit->fit.converged = fit->fit.converged && record.converged;
    weighted += record.objective_value * static_cast<double>(cf.n);
    fitted += static_cast<double>(cf.n);
  }
  if (fitted > 0) fit->fit.objective_value = weighted / fitted;
}

std::vector<ThresholdPlan> PlanGrid(size_t count, bool parallel, const std::string& path,
                                    const std::function<ThresholdPlan(size_t)>& plan) {
  std::vector<ThresholdPlan> plans(count);
  // Equal costs: started in threshold order. Planning is a pass over the
  // rows, small beside the fits.
  WithPath(path, [&] {
    RunLargestFirst(std::vector<double>(count, 1.0), parallel, [&](size_t k) { plans[k] = plan(k); });
  });
  return plans;
}

namespace {

bool SameDensity(const ThresholdFit& a, const ThresholdFit& b) {
  if (a.z_source != b.z_source || a.density.has_value() != b.density.has_value())
    return false;
  if (!a.density) return true;
  const DensityStandardiser &x = *a.density, &y = *b.density;
  auto same = [](const DensityStats& u, const DensityStats& v) { return u.mu == v.mu && u.sigma == v.sigma; };
  if (!same(x.pooled, y.pooled) || x.per_class.size() != y.per_class.size()) return false;
  for (size_t c = 0; c < x.per_class.size(); ++c) {
    if (x.per_class[c].has_value() != y.per_class[c].has_value()) return false;
    if (x.per_class[c] && !same(*x.per_class[c], *y.per_class[c])) return false;
  }
  return true;
}

// Settings equal as values: an integer read back from an artefact's JSON
// may come back unsigned where it was stored signed.
bool SameSettings(const Settings& a, const Settings& b) {
  if (a.size() != b.size()) return false;
  auto integer = [](const SettingValue& v, long double* out) {
    if (const auto* i = std::get_if<std::int64_t>(&v)) return *out = static_cast<long double>(*i), true;
    if (const auto* u = std::get_if<std::uint64_t>(&v)) return *out = static_cast<long double>(*u), true;
    return false;
  };
  for (auto x = a.begin(), y = b.begin(); x != a.end(); ++x, ++y) {
    if (x->first != y->first) return false;
    long double i = 0, j = 0;
    if (integer(x->second, &i) && integer(y->second, &j)) {
      if (i != j) return false;
    } else if (x->second != y->second) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool CanReuseGlobal(const Artefact& global, const Artefact& header,
                    const std::vector<ThresholdPlan>& plans, const Settings& settings,
                    std::uint64_t seed) {
  const ArtefactInput &a = global.input, &b = header.input;
  if (global.scope != Scope::kGlobal || global.method != header.method || global.gamma != header.gamma ||
      global.class_names != header.class_names || global.density_model != header.density_model ||
      a.path != b.path || a.sha256 != b.sha256 ||
      a.part != b.part || a.calib_fraction != b.calib_fraction || a.n_detections != b.n_detections ||
      global.fits.size() != plans.size()) {
    return false;
  }
  for (size_t k = 0; k < plans.size(); ++k) {
    const ThresholdFit &g = global.fits[k], &p = plans[k].fit;
    if (g.threshold != p.threshold || g.n != p.n || !SameDensity(g, p) || !SameSettings(g.fit.settings, settings) ||
        g.fit.seed != DeriveFitSeed(seed, k, -1)) {
      return false;
    }
  }
  return true;
}

void PlaceReusedGlobal(const Artefact& global, std::vector<ThresholdPlan>* plans) {
  for (size_t k = 0; k < plans->size(); ++k)
    PlaceFit(-1, global.fits[k].global, global.fits[k].fit, &(*plans)[k].fit);
}

std::vector<GridTask> GridTasks(const std::vector<ThresholdPlan>& plans, int outputs, bool skip_global) {
  std::vector<GridTask> tasks;
  for (size_t k = 0; k < plans.size(); ++k)
    for (size_t g = skip_global ? 1 : 0; g < plans[k].groups.size(); ++g)
      for (int j = outputs > 0 ? 0 : -1; j < std::max(outputs, 0); ++j) tasks.push_back({k, g, j});
  return tasks;
}

void RunGridTasks(const std::vector<GridTask>& tasks, const std::vector<ThresholdPlan>& plans,
                  const std::function<double(std::int64_t)>& cost, bool parallel,
                  const std::string& path, const std::function<void(size_t)>& fit) {
  std::vector<double> costs;
  costs.reserve(tasks.size());
  for (const GridTask& t : tasks)
    costs.push_back(cost(static_cast<std::int64_t>(plans[t.threshold].groups[t.group].rows.size())));
  WithPath(path, [&] { RunLargestFirst(costs, parallel, fit); });
}

std::vector<std::vector<size_t>> ThresholdChains(const std::vector<GridTask>& tasks,
                                                 const std::vector<ThresholdPlan>& plans) {
  std::vector<std::vector<size_t>> chains;
  std::map<std::pair<int, int>, size_t> chain_of;  // (label, output) -> chain
  for (size_t i = 0; i < tasks.size(); ++i) {
    const GridTask& t = tasks[i];
    const std::pair<int, int> key{plans[t.threshold].groups[t.group].label, t.output};
    const auto [it, added] = chain_of.emplace(key, chains.size());
    if (added) chains.emplace_back();
    chains[it->second].push_back(i);
  }
  return chains;
}

void RunGridChains(const std::vector<std::vector<size_t>>& chains, const std::vector<GridTask>& tasks,
                   const std::vector<ThresholdPlan>& plans, const std::function<double(std::int64_t)>& cost,
                   bool parallel, const std::string& path,
                   const std::function<void(size_t task, const size_t* previous)>& fit,
                   const std::function<void(size_t task, size_t above)>& revisit) {
  std::vector<double> costs;
  costs.reserve(chains.size());
  for (const std::vector<size_t>& chain : chains) {
    double total = 0.0;
    for (size_t i : chain) {
      const GridTask& t = tasks[i];
      total += cost(static_cast<std::int64_t>(plans[t.threshold].groups[t.group].rows.size()));
    }
    costs.push_back(total);
  }
  WithPath(path, [&] {
    RunLargestFirst(costs, parallel, [&](size_t c) {
      const std::vector<size_t>& chain = chains[c];
      for (size_t k = 0; k < chain.size(); ++k) fit(chain[k], k > 0 ? &chain[k - 1] : nullptr);
      if (!revisit) return;
      for (size_t k = chain.size(); k-- > 1;) revisit(chain[k - 1], chain[k]);
    });
  });
}

PolishFunction TwoStartPolish(std::function<FitResult(const std::vector<double>&)> refine,
                              std::vector<double> start) {
  // A refinement that fails leaves the point it started from: as scipy keeps
  // DE's result when its polish does not succeed.
  auto attempt = [refine](const std::vector<double>& from) {
    try {
      return refine(from);
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kFitFailed) throw;
      FitResult failed;
      failed.x = from;
      failed.value = std::numeric_limits<double>::infinity();
      failed.message = e.what();
      return failed;
    }
  };
  return [attempt, start = std::move(start)](const std::vector<double>& x0) {
    FitResult best = attempt(x0);
    const FitResult other = attempt(start);
    const std::int64_t evaluations = best.evaluations + other.evaluations;
    if (other.value < best.value) best = other;
    best.evaluations = evaluations;
    return best;
  };
}

}  // namespace calib::fit_internal
