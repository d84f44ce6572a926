// The auto fitter (docs/fitting.md): its local Newton solver, the Hessian
// passes it runs on, its starts, the exact search over an output scale for
// the MCA, and what the artefact records. Optima are scipy's and numpy's
// (tests/golden/auto_reference.py -> golden/data/auto_optima.json).
#include <catch2/catch.hpp>

#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "calib/calibrators.hpp"
#include "calib/fitters/box_newton.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/mca_scale_search.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/math.hpp"
#include "calib/rng.hpp"
#include "calib/simulate.hpp"
#include "simulated_slices.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

// f(x) = 0.5 (x - c)' A (x - c) + 1, A = [[2, 1], [1, 4]]: gradient and
// Hessian by hand.
class Quadratic final : public Objective {
 public:
  Quadratic(double c0, double c1) : c_{c0, c1} {}
  int dimension() const override { return 2; }
  std::string name() const override { return "quadratic"; }
  double Value(const double* x) const override {
    const double d0 = x[0] - c_[0], d1 = x[1] - c_[1];
    return 0.5 * (2 * d0 * d0 + 2 * d0 * d1 + 4 * d1 * d1) + 1.0;
  }
  bool HasGradient() const override { return true; }
  double ValueAndGradient(const double* x, double* g) const override {
    const double d0 = x[0] - c_[0], d1 = x[1] - c_[1];
    g[0] = 2 * d0 + d1;
    g[1] = d0 + 4 * d1;
    return Value(x);
  }
  bool HasHessian() const override { return true; }
  double ValueGradientHessian(const double* x, double* g, double* h) const override {
    h[0] = 2;
    h[1] = h[2] = 1;
    h[3] = 4;
    return ValueAndGradient(x, g);
  }

 private:
  double c_[2];
};

// The slices of these tests: a density term in the true logit, and (for the
// variances) a density term in the true variance, so that every map's
// density parameters have something to find.
ConfidenceSlice RandomConfidences(int n, std::uint64_t seed) {
  return test::SimulateConfidences(n, seed, 0.3, [](double l, double z) { return 0.6 * l - 0.3 + 0.4 * std::tanh(2 * z); });
}

VarianceSlice RandomVariances(int n, std::uint64_t seed, bool yaw) {
  return test::SimulateVariances(n, yaw, seed, [yaw](double v, double, double z) {
    return yaw ? 1.3 / v : 0.7 * v * (1 + 0.3 * std::tanh(z));
  });
}

const Detections& SmallSplit() {
  static const Detections d = [] {
    SimulationOptions s;
    s.seed = 5;
    s.samples = 30;
    return SimulateSplit(s, -1, 0);
  }();
  return d;
}

// The MCA of squared residuals q scaled by mu, by the metric's own path
// (standardised residuals, coverage curve, area), in percent.
double MetricMca(const std::vector<double>& q, double mu, McaVariant variant) {
  std::vector<double> r;
  for (double x : q) r.push_back(std::sqrt(mu * x));
  return 100.0 * MiscalibrationArea(ComputeCoverage(r, variant), variant);
}

}  // namespace

TEST_CASE("BoxNewton reaches a bounded quadratic's minimum", "[auto][newton]") {
  const Bounds box{{-5.0, -5.0}, {5.0, 5.0}};
  SECTION("inside the box: the centre, f = 1") {
    const FitResult r = BoxNewton(Quadratic(1.5, -2.0), box, {4.0, 4.0}, NewtonOptions{});
    CHECK(r.converged);
    CHECK(r.x[0] == Approx(1.5).margin(1e-12));
    CHECK(r.x[1] == Approx(-2.0).margin(1e-12));
    CHECK(r.value == Approx(1.0).margin(1e-15));
    CHECK(r.evaluations <= 4);  // a quadratic: one Newton step from anywhere
  }
  SECTION("the centre beyond a bound") {
    // c = (8, 0): at x0 = 5 the gradient 2 (5 - 8) + x1 < 0 pushes x0 out, so
    // x0 stays at 5 and x1 minimises 0.5 (4 x1^2 + 2 (5 - 8) x1): x1 = 3 / 4.
    const FitResult r = BoxNewton(Quadratic(8.0, 0.0), box, {0.0, 0.0}, NewtonOptions{});
    CHECK(r.converged);
    CHECK(r.x[0] == 5.0);
    CHECK(r.x[1] == Approx(0.75).margin(1e-12));
    CHECK(r.value == Approx(0.5 * (2 * 9 - 6 * 0.75 + 4 * 0.5625) + 1.0).margin(1e-12));
  }
  SECTION("a held parameter stays") {
    // x0 held at 2, c = (0, 0): x1 minimises 0.5 (4 x1^2 + 4 x1): x1 = -1 / 2.
    const FitResult r = BoxNewton(Quadratic(0.0, 0.0), box, {2.0, 3.0}, NewtonOptions{}, {true, false});
    CHECK(r.x[0] == 2.0);
    CHECK(r.x[1] == Approx(-0.5).margin(1e-12));
  }
}

TEST_CASE("the Hessian passes are the derivatives of the gradient passes", "[auto][kernels]") {
  const ConfidenceSlice s = RandomConfidences(1001, 3);
  const std::vector<std::vector<double>> points = {{1.7}, {0.7, -0.4}, {}, {}, {1.4, 2.5}, {0.6, -0.3, 1.2, -2.0},
                                                   {}, {0.8, 0.6, -0.2}};
  for (ClsMethod m : {ClsMethod::kTS, ClsMethod::kPS, ClsMethod::kDATS, ClsMethod::kDAPS, ClsMethod::kBeta}) {
    for (ConfidenceLoss loss : {ConfidenceLoss::kNll, ConfidenceLoss::kBrier}) {
      DYNAMIC_SECTION(ClsMethodName(m) << " " << ConfidenceLossName(loss)) {
        const auto f = MakeConfidenceObjective(m, loss, s, 0.3);
        const std::vector<double>& x = points[static_cast<size_t>(m)];
        const int k = f->dimension();
        std::vector<double> g(k), g2(k), h(k * k), up(k), down(k);
        const double value = f->ValueAndGradient(x.data(), g.data());
        CHECK(f->ValueGradientHessian(x.data(), g2.data(), h.data()) == Approx(value).epsilon(1e-14));
        for (int j = 0; j < k; ++j) CHECK(g2[j] == Approx(g[j]).epsilon(1e-12).margin(1e-15));
        for (int j = 0; j < k; ++j) {
          std::vector<double> a = x, b = x;
          const double step = 1e-6 * std::max(1.0, std::abs(x[j]));
          a[j] += step;
          b[j] -= step;
          f->ValueAndGradient(a.data(), up.data());
          f->ValueAndGradient(b.data(), down.data());
          for (int i = 0; i < k; ++i) {
            CHECK(h[i * k + j] == Approx((up[i] - down[i]) / (2 * step)).epsilon(1e-5).margin(1e-8));
            CHECK(h[i * k + j] == h[j * k + i]);
          }
        }
      }
    }
  }
  for (bool yaw : {false, true}) {
    const VarianceSlice v = RandomVariances(999, 4, yaw);
    const std::vector<std::vector<double>> reg_points = {{1.3}, {0.0004, 0.03}, {1.2, 0.004, 0.8}};
    for (RegMethod m : {RegMethod::kTS, RegMethod::kDepth, RegMethod::kDATS}) {
      DYNAMIC_SECTION(RegMethodName(m) << (yaw ? " yaw" : "")) {
        const auto f = MakeVarianceObjective(m, VarianceLoss::kGaussianNll, v, 0.3);
        const std::vector<double>& x = reg_points[static_cast<size_t>(m)];
        const int k = f->dimension();
        std::vector<double> g(k), h(k * k), up(k), down(k);
        f->ValueGradientHessian(x.data(), g.data(), h.data());
        for (int j = 0; j < k; ++j) {
          std::vector<double> a = x, b = x;
          const double step = 1e-6 * std::max(1e-3, std::abs(x[j]));
          a[j] += step;
          b[j] -= step;
          f->ValueAndGradient(a.data(), up.data());
          f->ValueAndGradient(b.data(), down.data());
          for (int i = 0; i < k; ++i)
            CHECK(h[i * k + j] == Approx((up[i] - down[i]) / (2 * step)).epsilon(1e-5).margin(1e-6));
        }
      }
    }
  }
}

TEST_CASE("auto reaches scipy's optimum where one start does not", "[auto][golden]") {
  const json golden = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/auto_optima.json");
  REQUIRE(golden["confidence"].size() == 2);
  for (const auto& c : golden["confidence"]) {
    const ClsMethod m = *ParseClsMethod(c["method"].get<std::string>());
    DYNAMIC_SECTION(ClsMethodName(m)) {
      const ConfidenceSlice s = test::ConfidenceSliceFrom(c);
      const double best = c["optimum"]["nll"].get<double>();
      // The case is one where L-BFGS-B from the identity stops in another basin.
      REQUIRE(c["identity_lbfgsb"].get<double>() > best * (1 + 1e-6));
      ClassificationFitOptions o;
      o.method = m;
      o.gamma = c["gamma"].get<double>();
      const FitResult automatic = FitConfidenceMap(o, s, 1);
      INFO(automatic.BriefReport());
      CHECK(automatic.fitter == "auto");
      CHECK(automatic.value <= best * (1 + 1e-9));
      CHECK(automatic.value >= best - 1e-12);  // scipy's best of 402 starts is the optimum
      const auto params = c["optimum"]["params"].get<std::vector<double>>();
      for (size_t j = 0; j < params.size(); ++j) CHECK(automatic.x[j] == Approx(params[j]).margin(1e-4));
      // DE with its polish (the paper's route, seed 1) and Ceres from the
      // identity are never lower.
      o.fitter = Fitter::kDe;
      CHECK(FitConfidenceMap(o, s, 1).value >= automatic.value * (1 - 1e-9));
      o.fitter = Fitter::kCeres;
      CHECK(FitConfidenceMap(o, s, 1).value > automatic.value * (1 + 1e-6));
    }
  }
}

TEST_CASE("the exact scale search finds the brute-force minimum of the MCA", "[auto][mca]") {
  SECTION("regression TS against numpy's search over every breakpoint") {
    const json golden = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/auto_optima.json");
    for (const auto& c : golden["scale"]) {
      VarianceSlice s;
      s.yaw = c["yaw"].get<bool>();
      const auto v = c["v"].get<std::vector<double>>(), r = c["residual"].get<std::vector<double>>();
      const auto n = static_cast<Eigen::Index>(v.size());
      s.v = Eigen::Map<const Eigen::ArrayXd>(v.data(), n);
      s.residual = Eigen::Map<const Eigen::ArrayXd>(r.data(), n);
      s.ego_dist = Eigen::ArrayXd::Zero(n);
      s.z = Eigen::ArrayXd::Zero(n);
      RegressionFitOptions o;
      o.method = RegMethod::kTS;
      const FitResult automatic = FitVarianceMap(o, s, 1);
      INFO(automatic.BriefReport());
      CHECK(automatic.value == Approx(c["optimum"]["mca"].get<double>()).margin(1e-9));
      o.fitter = Fitter::kDe;
      CHECK(FitVarianceMap(o, s, 1).value >= automatic.value - 1e-9);
    }
  }
  SECTION("both variants, both orientations, against every breakpoint by the metric's path") {
    Rng rng(9);
    for (McaVariant variant : {McaVariant::kDesign, McaVariant::kUncertaintyToolbox}) {
      for (bool concentration : {false, true}) {
        std::vector<double> q;
        for (int i = 0; i < 157; ++i) {
          const double t = rng.Normal() * (1.0 + 0.5 * rng.Uniform());
          q.push_back(2.3 * t * t);
        }
        q.push_back(0.0);  // an exact zero residual, covered at every level
        const double lo = 0.05, hi = 30.0;
        const OutputScale best = BestOutputScale(q, concentration, lo, hi, variant);
        // Every breakpoint mu = H_k / q_i inside, and the ends: the minimum over
        // the midpoints of consecutive ones.
        const CoverageLevels& levels = LevelsOf(variant);
        const double mu_lo = concentration ? lo : 1.0 / hi, mu_hi = concentration ? hi : 1.0 / lo;
        std::vector<double> mus = {mu_lo, mu_hi};
        for (double h : levels.half_widths)
          if (h > 0 && std::isfinite(h))
            for (double x : q)
              if (x > 0 && h * h / x > mu_lo && h * h / x < mu_hi) mus.push_back(h * h / x);
        std::sort(mus.begin(), mus.end());
        double brute = MetricMca(q, mu_lo, variant);
        for (size_t i = 1; i < mus.size(); ++i)
          brute = std::min(brute, MetricMca(q, std::sqrt(mus[i - 1] * mus[i]), variant));
        brute = std::min(brute, MetricMca(q, mu_hi, variant));
        const double mu = concentration ? best.factor : 1.0 / best.factor;
        CHECK(best.value == Approx(brute).margin(1e-12));
        CHECK(MetricMca(q, mu, variant) == Approx(brute).margin(1e-12));
        CHECK(best.factor >= lo);
        CHECK(best.factor <= hi);
      }
    }
  }
}

TEST_CASE("auto never ends above DE on regression fits", "[auto][mca]") {
  for (bool yaw : {false, true}) {
    const VarianceSlice s = RandomVariances(1500, 12, yaw);
    for (RegMethod m : {RegMethod::kTS, RegMethod::kDepth, RegMethod::kDATS}) {
      for (VarianceLoss loss : {VarianceLoss::kMca, VarianceLoss::kGaussianNll}) {
        DYNAMIC_SECTION(RegMethodName(m) << " " << VarianceLossName(loss) << (yaw ? " yaw" : "")) {
          RegressionFitOptions o;
          o.method = m;
          o.loss = loss;
          const FitResult automatic = FitVarianceMap(o, s, 5);
          o.fitter = Fitter::kDe;
          const FitResult de = FitVarianceMap(o, s, 5);
          INFO(automatic.BriefReport() << "\n" << de.BriefReport());
          CHECK(automatic.value <= de.value + 1e-9 * std::max(1.0, std::abs(de.value)));
        }
      }
    }
  }
}

TEST_CASE("the artefact records auto's starts, evaluations and the one kept", "[auto][artefact]") {
  const Detections& d = SmallSplit();
  const auto rows = test::AllRows(d);
  int records = 0;
  auto check_record = [&](const json& fit) {
    ++records;
    CHECK(fit["fitter"] == "auto");
    const json& starts = fit["starts"];
    REQUIRE(starts.size() >= 3);  // naive, identity and the gain grid at least
    std::int64_t evaluations = 0;
    int kept = 0;
    for (const json& s : starts) {
      evaluations += s["evaluations"].get<std::int64_t>();
      if (s["kept"].get<bool>()) {
        ++kept;
        CHECK(s["objective_value"] == fit["objective_value"]);
        CHECK(s["converged"] == fit["converged"]);
      }
      CHECK(s["objective_value"].get<double>() >= fit["objective_value"].get<double>());
    }
    CHECK(kept == 1);
    CHECK(evaluations == fit["evaluations"].get<std::int64_t>());
    CHECK(fit["settings"]["local"] == "newton");
  };
  for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
    ClassificationFitOptions o;
    o.method = ClsMethod::kDAPS;
    o.scope = scope;
    o.thresholds = {0.1, 0.3};
    o.min_class_samples = 30;
    const Artefact a = FitClassificationArtefact(d, rows, o, ArtefactInput{});
    const json j = io::ArtefactToJson(a);
    // A class-wise threshold's own record holds the totals; each fit's is
    // its class's (or, global scope, the threshold's).
    for (const json& fit : j["fits"]) {
      if (scope == Scope::kGlobal) check_record(fit["fit"]);
      for (const auto& [name, c] : fit["classes"].items())
        if (c.contains("fit") && !c["fit"].is_null()) check_record(c["fit"]);
    }
    if (scope == Scope::kGlobal) {
      // The second threshold starts from the first one's minima.
      CHECK(j["fits"][1]["fit"]["starts"][0]["start"] == "warm-1");
    }
    // Written and read back, the records are the same.
    const auto path = test::TempDir("auto_artefact") / "a.json";
    io::WriteArtefact(path, a);
    CHECK(io::ArtefactToJson(io::ReadArtefact(path)) == j);
  }
  CHECK(records > 4);
  // Regression: each output's searches, one kept per output.
  RegressionFitOptions o;
  o.method = RegMethod::kDATS;
  o.thresholds = {0.3};
  const json r = io::ArtefactToJson(FitRegressionArtefact(d, rows, o, ArtefactInput{}));
  const json& fit = r["fits"][0]["fit"];
  CHECK(fit["fitter"] == "auto");
  int kept = 0;
  for (const json& s : fit["starts"]) kept += s["kept"].get<bool>() ? 1 : 0;
  CHECK(kept == kBoxDims);
}

namespace {

// The mean NLL of sigmoid(f(l)) written out here: log(1 + exp(m)) - y m.
template <typename F>
double HandNll(const ConfidenceSlice& s, F logit) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    const double m = logit(s.logit(i));
    sum += std::log1p(std::exp(-std::abs(m))) + std::max(m, 0.0) - s.y(i) * m;
  }
  return sum / static_cast<double>(s.size());
}

}  // namespace

TEST_CASE("auto solves a one-basin NLL once and reaches its minimum", "[auto][one-basin]") {
  const ConfidenceSlice s = RandomConfidences(3000, 41);
  for (ClsMethod m : {ClsMethod::kTS, ClsMethod::kPS, ClsMethod::kBeta}) {
    DYNAMIC_SECTION(ClsMethodName(m)) {
      ClassificationFitOptions o;
      o.method = m;
      const FitResult automatic = FitConfidenceMap(o, s, 1);
      INFO(automatic.BriefReport());
      REQUIRE(automatic.starts.size() == 1);
      CHECK(automatic.starts[0].start == "identity");
      CHECK(automatic.converged);
      CHECK_THAT(automatic.message, Catch::StartsWith("one basin"));
      // DE with its polish (seed 1) is not lower.
      o.fitter = Fitter::kDe;
      CHECK(FitConfidenceMap(o, s, 1).value >= automatic.value * (1 - 1e-12));
      // A brute-force grid over the box (log-spaced T; a and b) finds nothing lower.
      if (m == ClsMethod::kTS) {
        CHECK(HandNll(s, [&](double l) { return l / automatic.x[0]; }) == Approx(automatic.value).epsilon(1e-12));
        for (int k = 0; k <= 4000; ++k) {
          const double t = 0.05 * std::pow(400.0, k / 4000.0);
          CHECK(HandNll(s, [t](double l) { return l / t; }) >= automatic.value * (1 - 1e-13));
        }
      }
      if (m == ClsMethod::kPS) {
        for (int i = 0; i <= 100; ++i)
          for (int j = 0; j <= 100; ++j) {
            const double a = 0.01 + 9.99 * i / 100.0, b = -10.0 + 0.2 * j;
            CHECK(HandNll(s, [a, b](double l) { return a * l + b; }) >= automatic.value * (1 - 1e-13));
          }
      }
    }
  }
  // From the previous threshold's minimum, the warm start alone.
  ClassificationFitOptions o;
  o.method = ClsMethod::kPS;
  const FitResult first = FitConfidenceMap(o, s, 1);
  const FitResult warm = FitConfidenceMap(o, s, 1, {first.x});
  REQUIRE(warm.starts.size() == 1);
  CHECK(warm.starts[0].start == "warm-1");
  CHECK(warm.value == Approx(first.value).epsilon(1e-14));
  // The density-aware maps keep the multi-start search.
  o.method = ClsMethod::kDATS;
  CHECK(FitConfidenceMap(o, s, 1).starts.size() >= 2);
}

TEST_CASE("the naive start is the naive method's optimum and begins at the neighbour's", "[auto][naive]") {
  const ConfidenceSlice s = RandomConfidences(20000, 43);  // above grid_below_rows: starts in pairs
  ClassificationFitOptions o;
  o.method = ClsMethod::kDATS;
  const FitResult first = FitConfidenceMap(o, s, 1);
  REQUIRE(first.naive.size() == 2);
  CHECK(first.naive[1] == 0.0);  // s_T held at 0
  // Its T is TS's optimum on the same slice.
  ClassificationFitOptions ts = o;
  ts.method = ClsMethod::kTS;
  CHECK(first.naive[0] == Approx(FitConfidenceMap(ts, s, 1).x[0]).epsilon(1e-8));
  // Begun there, the naive start needs fewer evaluations and ends where it did.
  const FitResult again = FitConfidenceMap(o, s, 1, {}, first.naive);
  auto naive_evaluations = [](const FitResult& r) {
    for (const StartRecord& st : r.starts)
      if (st.start == "naive") return st.evaluations;
    return std::int64_t{-1};
  };
  REQUIRE(naive_evaluations(first) > 0);
  CHECK(naive_evaluations(again) > 0);
  CHECK(naive_evaluations(again) < naive_evaluations(first));
  CHECK(again.value == Approx(first.value).epsilon(1e-12));
}

TEST_CASE("back down the thresholds: a basin that opens above reaches the threshold below", "[auto][above][cli]") {
  // Simulated data on which the forward chain alone ends the car class at
  // threshold 0.3 in a basin 5.7e-7 above DE's (found by
  // benchmarks/auto_compare.py on data of another seed than the default).
  const auto dir = test::TempDir("auto_above");
  REQUIRE(test::RunCalib("synth --out '" + dir.string() + "' --seed 7 --samples 3000 --no-shift --float64")
              .exit_status == 0);
  const std::string data = (dir / "val.h5").string();
  const auto fit = [&](const std::string& args, const std::string& out) {
    const auto r = test::RunCalib("fit --data '" + data + "' --task cls --method DA-TS --scope classwise --quiet --out '" +
                                  (dir / out).string() + "' " + args);
    INFO(r.output);
    REQUIRE(r.exit_status == 0);
    return test::LoadJson(dir / out);
  };
  const json automatic = fit("--thresholds 0.25,0.3,0.35", "auto.json");
  const json de = fit("--thresholds 0.3 --fitter de --seed 1", "de.json");
  const json& car = automatic["fits"][1]["classes"]["car"]["fit"];
  REQUIRE(automatic["fits"][1]["threshold"] == 0.3);
  const double de_value = de["fits"][0]["classes"]["car"]["fit"]["objective_value"].get<double>();
  CHECK(car["objective_value"].get<double>() <= de_value * (1 + 1e-9));
  // The forward starts end higher; the solve from 0.35's optimum is kept.
  bool above_kept = false;
  for (const json& s : car["starts"]) {
    if (s["start"] == "above") above_kept = s["kept"].get<bool>();
    else CHECK(s["objective_value"].get<double>() > de_value * (1 + 1e-7));
  }
  CHECK(above_kept);
  CHECK(automatic["fits"][1]["classes"]["car"]["fit"]["settings"]["starts"] ==
        "warm, naive, identity, gain grid, sobol; then the optimum above");
}
