#include "calib/fitters/nlopt_search.hpp"
#include "calib/fitters/fit_settings.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <nlopt.hpp>
#include <ostream>

#include "calib/error.hpp"

namespace calib {
namespace {

constexpr std::array<std::string_view, 4> kNames = {"GN_CRS2_LM", "GN_ISRES", "GN_DIRECT_L",
                                                    "G_MLSL_LDS"};

struct CallbackData {
  const Objective* objective = nullptr;
  std::int64_t evaluations = 0;
  std::exception_ptr error;
};

double Callback(unsigned n, const double* x, double* grad, void* raw) {
  auto* data = static_cast<CallbackData*>(raw);
  (void)n;
  try {
    ++data->evaluations;
    double v;
    if (grad) {
      v = data->objective->ValueAndGradient(x, grad);
    } else {
      v = data->objective->Value(x);
    }
    // NLopt cannot handle NaN; a huge value steers it away instead.
    return std::isnan(v) ? 1e300 : v;
  } catch (...) {
    data->error = std::current_exception();
    throw nlopt::forced_stop();
  }
}

nlopt::algorithm ToNlopt(NloptAlgorithm a) {
  switch (a) {
    case NloptAlgorithm::kCrs2Lm: return nlopt::GN_CRS2_LM;
    case NloptAlgorithm::kIsres: return nlopt::GN_ISRES;
    case NloptAlgorithm::kDirectL: return nlopt::GN_DIRECT_L;
    case NloptAlgorithm::kMlslLds: return nlopt::G_MLSL_LDS;
  }
  return nlopt::GN_CRS2_LM;
}

std::string ResultText(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maximum evaluations reached";
    case nlopt::MAXTIME_REACHED: return "maximum time reached";
    default: return "code " + std::to_string(static_cast<int>(r));
  }
}

struct PhaseResult {
  std::vector<double> x;
  double value;
  std::string message;
  bool converged;
};

// Runs one optimisation. A local polish may fail (NLopt's L-BFGS reports a
// generic failure when its line search cannot progress, typically at an
// optimum): with `tolerate_failure` that returns an infinite value instead.
PhaseResult RunPhase(nlopt::opt& opt, std::vector<double> x, CallbackData& data,
                     std::string_view phase, bool tolerate_failure = false) {
  double value = HUGE_VAL;
  PhaseResult out;
  try {
    const nlopt::result r = opt.optimize(x, value);
    out.message = std::string(phase) + ": " + ResultText(r);
    out.converged = r == nlopt::SUCCESS || r == nlopt::FTOL_REACHED || r == nlopt::XTOL_REACHED ||
                    r == nlopt::STOPVAL_REACHED;
  } catch (const nlopt::forced_stop&) {
    if (data.error) std::rethrow_exception(data.error);
    throw Error(ErrorCode::kFitFailed, std::string("NLopt ") + std::string(phase) + " was stopped");
  } catch (const nlopt::roundoff_limited&) {
    // Can come at an exact optimum: keep the best point found.
    out.message = std::string(phase) + ": roundoff limited";
    out.converged = true;
    value = opt.last_optimum_value();
  } catch (const std::invalid_argument& e) {
    throw Error(ErrorCode::kFitFailed, std::string("NLopt ") + std::string(phase) +
                                           " rejected its arguments: " + e.what());
  } catch (const std::bad_alloc&) {
    throw Error(ErrorCode::kFitFailed, std::string("NLopt ") + std::string(phase) + " ran out of memory");
  } catch (const std::runtime_error& e) {
    if (data.error) std::rethrow_exception(data.error);
    if (tolerate_failure) {
      out.x = x;
      out.value = HUGE_VAL;
      out.message = std::string(phase) + ": " + e.what() + " (kept the previous point)";
      out.converged = false;
      return out;
    }
    throw Error(ErrorCode::kFitFailed, std::string("NLopt ") + std::string(phase) +
                                           " failed: " + e.what());
  }
  if (data.error) std::rethrow_exception(data.error);
  out.x = x;
  out.value = value;
  return out;
}

}  // namespace

std::string_view NloptAlgorithmName(NloptAlgorithm a) { return kNames[static_cast<size_t>(a)]; }

bool NloptOptions::IsValid(std::string* error) const {
  if (!InSettingRange("nlopt-maxeval", max_evaluations, "max_evaluations", error)) return false;
  if (!(ftol_rel >= 0.0) || !(xtol_rel >= 0.0)) {
    *error = "ftol_rel and xtol_rel must be >= 0";
    return false;
  }
  if (population < 0) {
    *error = "population must be >= 0";
    return false;
  }
  return true;
}

FitResult NloptSearch(const Objective& objective, const Bounds& bounds,
                      const std::vector<double>& start, const NloptOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("nlopt: " + why);
  if (!bounds.IsValid(&why)) ThrowUsage("nlopt: " + why);
  const auto t0 = std::chrono::steady_clock::now();
  const unsigned n = static_cast<unsigned>(objective.dimension());
  std::vector<double> x(start);
  for (unsigned j = 0; j < n; ++j) x[j] = std::clamp(x[j], bounds.lower[j], bounds.upper[j]);

  CallbackData data;
  data.objective = &objective;
  FitResult result;
  result.fitter = "nlopt:" + std::string(NloptAlgorithmName(options.algorithm));
  PhaseResult global;
  {
    // NLopt's generator is thread-local: seeding here, on the thread that
    // runs the search, makes it reproducible whatever else runs.
    nlopt::srand(options.seed);
    nlopt::opt opt(ToNlopt(options.algorithm), n);
    opt.set_lower_bounds(bounds.lower);
    opt.set_upper_bounds(bounds.upper);
    opt.set_min_objective(Callback, &data);
    opt.set_maxeval(options.max_evaluations);
    opt.set_ftol_rel(options.ftol_rel);
    opt.set_xtol_rel(options.xtol_rel);
    if (options.population > 0) opt.set_population(static_cast<unsigned>(options.population));
    if (options.algorithm == NloptAlgorithm::kMlslLds) {
      nlopt::opt local(objective.HasGradient() ? nlopt::LD_LBFGS : nlopt::LN_BOBYQA, n);
      local.set_ftol_rel(options.ftol_rel);
      local.set_xtol_rel(options.xtol_rel);
      opt.set_local_optimizer(local);
    }
    global = RunPhase(opt, x, data, NloptAlgorithmName(options.algorithm));
  }
  result.x = global.x;
  result.value = global.value;
  result.message = global.message;
  result.converged = global.converged;
  if (options.verbosity > 0 && options.log) {
    *options.log << "nlopt " << NloptAlgorithmName(options.algorithm) << ": " << global.value
                 << " after " << data.evaluations << " evaluations (" << global.message << ")\n";
  }
  if (options.polish && objective.HasGradient()) {
    // Refine from the global best and from the start point: a saturating
    // density gain makes the far corners of the box local minima that a
    // stochastic global phase can settle in, while the start (the identity
    // map for calibrators) lies in the basin of the interior optimum.
    for (const std::vector<double>* from : {&global.x, &x}) {
      nlopt::opt local(nlopt::LD_LBFGS, n);
      local.set_lower_bounds(bounds.lower);
      local.set_upper_bounds(bounds.upper);
      local.set_min_objective(Callback, &data);
      local.set_maxeval(10000);
      local.set_ftol_rel(1e-15);
      local.set_xtol_rel(1e-12);
      const PhaseResult polished = RunPhase(local, *from, data, "LD_LBFGS polish", true);
      if (polished.value < result.value) {
        result.x = polished.x;
        result.value = polished.value;
      }
      if (from == &global.x) result.message += "; " + polished.message;
    }
  }
  result.evaluations = data.evaluations;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace calib
