// Scheduling of the fits: thresholds x {global, each class} x outputs run as
// independent tasks, largest first, and the artefact is the same bits at 1
// and 2 threads and in the serial order, for every fitter route.
#include <tbb/global_control.h>

#include <catch2/catch.hpp>
#include <atomic>
#include <mutex>

#include "calib/calibrators.hpp"
#include "calib/error.hpp"
#include "calib/fitters/fit_cost.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/schedule.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/simulate.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

// The artefact's JSON without its timings, the one member that may differ.
json WithoutSeconds(json j) {
  if (j.is_object()) {
    j.erase("seconds");
    for (auto& [key, value] : j.items()) value = WithoutSeconds(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = WithoutSeconds(value);
  }
  return j;
}

// A small simulated validation split: about 900 detections over the ten
// classes, so that class-wise fits have both fitted and fallback classes.
const Detections& SmallSplit() {
  static const Detections d = [] {
    SimulationOptions s;
    s.seed = 21;
    s.samples = 20;
    return SimulateSplit(s, -1, 0);
  }();
  return d;
}

// Budgets small enough for a fast test: the claim is equality, not quality.
template <typename Options>
void SmallBudgets(Options* o) {
  o->thresholds = {0.1, 0.4};
  o->seed = 17;
  o->de.popsize = 5;
  o->de.maxiter = 5;
  o->nlopt.max_evaluations = 100;
  o->ceres.max_iterations = 40;
  o->min_class_samples = 30;
}

// The artefact of `fit` at 1 and at 2 threads, and in serial order.
template <typename Fit>
void CheckSameAtAnyThreadCount(const Fit& fit) {
  json serial, one, two;
  const Artefact a = fit(false);
  serial = WithoutSeconds(io::ArtefactToJson(a));
  // Class-wise, both kinds of class occur: fitted, and fallback copies of
  // the global set (which depend on the global task's result).
  if (a.scope == Scope::kClasswise) {
    int fitted = 0, fallback = 0;
    for (const ClassFit& c : a.fits[0].classes) ++(c.fallback ? fallback : fitted);
    CHECK(fitted >= 2);
    CHECK(fallback >= 1);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = WithoutSeconds(io::ArtefactToJson(fit(true)));
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = WithoutSeconds(io::ArtefactToJson(fit(true)));
  }
  CHECK(one == serial);
  CHECK(two == serial);
}

}  // namespace

TEST_CASE("LargestFirst orders by decreasing cost, ties by index", "[schedule]") {
  CHECK(LargestFirst({1.0, 5.0, 3.0, 5.0, 0.0}) == std::vector<size_t>{1, 3, 2, 0, 4});
  CHECK(LargestFirst({}).empty());
}

TEST_CASE("RunLargestFirst runs every task once, in cost order on one thread", "[schedule]") {
  const std::vector<double> costs = {2.0, 7.0, 7.0, 1.0, 4.0};
  for (bool parallel : {false, true}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    std::vector<size_t> started;
    RunLargestFirst(costs, parallel, [&](size_t i) { started.push_back(i); });
    // Serial keeps index order; parallel on a single thread shows the order
    // tasks are taken in.
    CHECK(started == (parallel ? std::vector<size_t>{1, 2, 4, 0, 3} : std::vector<size_t>{0, 1, 2, 3, 4}));
  }
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
  std::vector<std::atomic<int>> runs(100);
  RunLargestFirst(std::vector<double>(100, 1.0), true, [&](size_t i) { ++runs[i]; });
  for (const auto& r : runs) CHECK(r == 1);
}

TEST_CASE("RunLargestFirst rethrows the failure of the smallest index", "[schedule]") {
  // Tasks 1 and 3 fail; 3 is the largest and starts first on a parallel run.
  const std::vector<double> costs = {1.0, 2.0, 1.0, 9.0, 1.0};
  for (int threads : {1, 2}) {
    for (bool parallel : {false, true}) {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
      std::mutex mutex;
      std::vector<size_t> ran;
      try {
        RunLargestFirst(costs, parallel, [&](size_t i) {
          {
            std::lock_guard<std::mutex> lock(mutex);
            ran.push_back(i);
          }
          if (i == 1 || i == 3) throw Error(ErrorCode::kFitFailed, "task " + std::to_string(i));
        });
        FAIL("no exception");
      } catch (const Error& e) {
        CHECK(std::string(e.what()) == "task 1");
      }
      // Task 0 comes before the failure and always runs; task 4 after it
      // never starts once task 1 has failed, on one thread (serial: 2 neither).
      CHECK(std::find(ran.begin(), ran.end(), 0) != ran.end());
      if (threads == 1 && !parallel) CHECK(ran == std::vector<size_t>{0, 1});
    }
  }
}

TEST_CASE("classification artefacts are the same bits at 1 and 2 threads", "[fit][determinism][schedule]") {
  const Detections& d = SmallSplit();
  const auto rows = test::AllRows(d);
  struct Route {
    ClsMethod method;
    Fitter fitter;
  };
  for (const Route& r : {Route{ClsMethod::kDATS, Fitter::kDe}, Route{ClsMethod::kDATS, Fitter::kNlopt},
                         Route{ClsMethod::kDATS, Fitter::kCeres}, Route{ClsMethod::kDAIR, Fitter::kDe},
                         Route{ClsMethod::kDAIR, Fitter::kNlopt}, Route{ClsMethod::kDATS, Fitter::kAuto},
                         Route{ClsMethod::kDAPS, Fitter::kAuto}, Route{ClsMethod::kDAIR, Fitter::kAuto}}) {
    for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
      DYNAMIC_SECTION(ClsMethodName(r.method) << " " << FitterName(r.fitter) << " " << ScopeName(scope)) {
        ClassificationFitOptions o;
        o.method = r.method;
        o.fitter = r.fitter;
        o.scope = scope;
        o.de.updating = DeUpdating::kDeferred;  // DE's own parallel loop runs too
        SmallBudgets(&o);
        CheckSameAtAnyThreadCount([&](bool parallel) {
          o.parallel_thresholds = parallel;
          return FitClassificationArtefact(d, rows, o, ArtefactInput{});
        });
      }
    }
  }
}

TEST_CASE("regression artefacts are the same bits at 1 and 2 threads", "[fit][determinism][schedule]") {
  const Detections& d = SmallSplit();
  const auto rows = test::AllRows(d);
  struct Route {
    Fitter fitter;
    VarianceLoss loss;  // Ceres needs the smooth Gaussian NLL
  };
  for (const Route& r : {Route{Fitter::kDe, VarianceLoss::kMca}, Route{Fitter::kNlopt, VarianceLoss::kMca},
                         Route{Fitter::kCeres, VarianceLoss::kGaussianNll}, Route{Fitter::kAuto, VarianceLoss::kMca},
                         Route{Fitter::kAuto, VarianceLoss::kGaussianNll}}) {
    for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
      DYNAMIC_SECTION(FitterName(r.fitter) << " " << VarianceLossName(r.loss) << " " << ScopeName(scope)) {
        RegressionFitOptions o;
        o.method = RegMethod::kDATS;
        o.fitter = r.fitter;
        o.loss = r.loss;
        o.scope = scope;
        SmallBudgets(&o);
        CheckSameAtAnyThreadCount([&](bool parallel) {
          o.parallel_thresholds = parallel;
          return FitRegressionArtefact(d, rows, o, ArtefactInput{});
        });
      }
    }
  }
}

TEST_CASE("the expected cost counts the fits an artefact runs", "[schedule]") {
  const Detections& d = SmallSplit();
  const auto rows = test::AllRows(d);
  RegressionFitOptions o;
  o.method = RegMethod::kDATS;
  o.scope = Scope::kClasswise;
  SmallBudgets(&o);
  o.fitter = Fitter::kNlopt;
  const Artefact a = FitRegressionArtefact(d, rows, o, ArtefactInput{});
  // Seven outputs of the global fit and of every class fitted, with the rows
  // the artefact records.
  double expected = 0.0;
  int fallback = 0;
  for (const ThresholdFit& f : a.fits) {
    expected += 7 * ExpectedFitSeconds(o, f.n);
    for (const ClassFit& c : f.classes) {
      if (c.fallback) ++fallback;
      else expected += 7 * ExpectedFitSeconds(o, c.n);
    }
  }
  CHECK(fallback > 0);
  CHECK(ExpectedArtefactSeconds(d, rows, o) == Approx(expected).epsilon(1e-12));
  // More rows, more cost.
  CHECK(ExpectedFitSeconds(o, 2000) > ExpectedFitSeconds(o, 1000));
}

namespace {

// A class-wise fit given the global artefact of the same options
// (global_fits, as calib sweep passes it) against the same fit alone: the
// same artefact; with a global artefact whose parameters were altered, those
// parameters (so they were taken, not refitted), also once read back from
// its JSON; with a global artefact of other settings, ignored.
template <typename Options, typename Fit, typename Alter>
void CheckGlobalReuse(Options o, const Fit& fit, const Alter& alter) {
  o.scope = Scope::kGlobal;
  const Artefact global = fit(o);
  o.scope = Scope::kClasswise;
  const json alone = WithoutSeconds(io::ArtefactToJson(fit(o)));
  o.global_fits = &global;
  CHECK(WithoutSeconds(io::ArtefactToJson(fit(o))) == alone);

  Artefact altered = global;
  for (ThresholdFit& f : altered.fits) alter(&f.global);
  o.global_fits = &altered;
  const Artefact reused = fit(o);
  for (size_t k = 0; k < reused.fits.size(); ++k) {
    CHECK(io::ArtefactToJson(reused)["fits"][k]["global"] == io::ArtefactToJson(altered)["fits"][k]["global"]);
    CHECK(io::ArtefactToJson(reused)["fits"][k]["global"] != alone["fits"][k]["global"]);
  }

  // Read back from its JSON, as a sweep keeps a global artefact from disk.
  const Artefact read_back = io::ArtefactFromJson(io::ArtefactToJson(altered), "altered.json");
  o.global_fits = &read_back;
  CHECK(io::ArtefactToJson(fit(o))["fits"][0]["global"] == io::ArtefactToJson(altered)["fits"][0]["global"]);

  Options other = o;
  other.scope = Scope::kGlobal;
  other.seed = o.seed + 1;
  other.global_fits = nullptr;
  const Artefact other_seed = fit(other);
  o.global_fits = &other_seed;
  CHECK(WithoutSeconds(io::ArtefactToJson(fit(o))) == alone);
}

}  // namespace

TEST_CASE("a class-wise fit takes its global fits from the global artefact of the same options",
          "[fit][schedule]") {
  const Detections& d = SmallSplit();
  const auto rows = test::AllRows(d);
  for (ClsMethod m : kAllClsMethods) {
    DYNAMIC_SECTION("cls " << ClsMethodName(m)) {
      ClassificationFitOptions o;
      o.method = m;
      SmallBudgets(&o);
      CheckGlobalReuse(
          o, [&](const ClassificationFitOptions& x) { return FitClassificationArtefact(d, rows, x, ArtefactInput{}); },
          [m](ParameterSet* set) {
            // Moved by 0.125, inward where that would leave the bounds.
            auto& c = std::get<ClassificationCalibrator>(*set);
            for (size_t j = 0; j < c.params.size(); ++j) {
              const double upper = maps::TraitsOf(m).params[j].upper;
              c.params[j] += c.params[j] + 0.125 <= upper ? 0.125 : -0.125;
            }
            for (double& y : c.isotonic.y) y *= 0.5;
            for (double& v : c.histogram.values) v *= 0.5;
          });
    }
  }
  for (RegMethod m : kAllRegMethods) {
    DYNAMIC_SECTION("reg " << RegMethodName(m)) {
      RegressionFitOptions o;
      o.method = m;
      SmallBudgets(&o);
      CheckGlobalReuse(
          o, [&](const RegressionFitOptions& x) { return FitRegressionArtefact(d, rows, x, ArtefactInput{}); },
          [](ParameterSet* set) {
            for (auto& output : std::get<RegressionCalibrator>(*set).params)
              for (double& p : output) p += 0.125;
          });
    }
  }
}
