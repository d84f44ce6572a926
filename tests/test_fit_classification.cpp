// Fitting the confidence calibrators: the three routes agree with each other
// and with scipy's optimum, known parameters are recovered within their
// statistical error, class-wise fits recover per-class parameters, and fits
// are reproducible.
#include <catch2/catch.hpp>
#include <Eigen/Dense>
#include <atomic>
#include <cmath>

#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/math.hpp"
#include "calib/rng.hpp"
#include "simulated_slices.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

const ClassificationCalibrator& Cls(const ParameterSet& set) {
  return std::get<ClassificationCalibrator>(set);
}

// Standard errors from the inverse observed Fisher information n * H, with H
// the Hessian of the mean NLL at the estimate (central differences of the
// analytic gradient).
std::vector<double> StandardErrors(const Objective& f, const std::vector<double>& x, double n) {
  const int k = f.dimension();
  Eigen::MatrixXd h(k, k);
  for (int j = 0; j < k; ++j) {
    std::vector<double> up = x, down = x, gu(k), gd(k);
    const double step = 1e-5 * std::max(1.0, std::abs(x[j]));
    up[j] += step;
    down[j] -= step;
    f.ValueAndGradient(up.data(), gu.data());
    f.ValueAndGradient(down.data(), gd.data());
    for (int i = 0; i < k; ++i) h(i, j) = (gu[i] - gd[i]) / (2 * step);
  }
  const Eigen::MatrixXd cov = (0.5 * (h + h.transpose()) * n).inverse();
  std::vector<double> se;
  for (int j = 0; j < k; ++j) se.push_back(std::sqrt(cov(j, j)));
  return se;
}

FitResult FitBy(Fitter fitter, ClsMethod m, const ConfidenceSlice& s, std::uint64_t seed,
                NloptAlgorithm algorithm = NloptAlgorithm::kCrs2Lm) {
  ClassificationFitOptions o;
  o.method = m;
  o.fitter = fitter;
  o.nlopt.algorithm = algorithm;
  return FitConfidenceMap(o, s, seed);
}

const ClsMethod kParametric[] = {ClsMethod::kTS, ClsMethod::kPS, ClsMethod::kDATS, ClsMethod::kDAPS};

}  // namespace

TEST_CASE("de, nlopt, ceres and auto reach scipy's NLL optimum", "[fit][golden]") {
  const json golden = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/parametric_optima.json");
  REQUIRE(golden["gamma"].get<double>() == 0.2);
  for (const auto& c : golden["cases"]) {
    const ConfidenceSlice s = test::ConfidenceSliceFrom(c);
    for (ClsMethod m : kParametric) {
      const json& opt = c["optima"][std::string(ClsMethodName(m))];
      const double best = opt["nll"].get<double>();
      const auto params = opt["params"].get<std::vector<double>>();
      for (Fitter fitter : {Fitter::kDe, Fitter::kNlopt, Fitter::kCeres, Fitter::kAuto}) {
        DYNAMIC_SECTION(c["name"].get<std::string>() << " " << ClsMethodName(m) << " " << FitterName(fitter)) {
          const FitResult r = FitBy(fitter, m, s, 11);
          INFO(r.BriefReport());
          CHECK(std::abs(r.value - best) <= 1e-6 * best);
          // Not below the optimum beyond rounding: scipy's point is optimal.
          CHECK(r.value >= best - 1e-12);
          for (size_t j = 0; j < params.size(); ++j) CHECK(r.x[j] == Approx(params[j]).epsilon(1e-3));
        }
      }
    }
  }
}

TEST_CASE("every NLopt global algorithm reaches the optimum", "[fit][nlopt]") {
  const json golden = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/parametric_optima.json");
  const ConfidenceSlice s = test::ConfidenceSliceFrom(golden["cases"][1]);
  for (NloptAlgorithm a : {NloptAlgorithm::kCrs2Lm, NloptAlgorithm::kIsres, NloptAlgorithm::kDirectL,
                           NloptAlgorithm::kMlslLds}) {
    DYNAMIC_SECTION(NloptAlgorithmName(a)) {
      const double best = golden["cases"][1]["optima"]["DA-TS"]["nll"].get<double>();
      const FitResult r = FitBy(Fitter::kNlopt, ClsMethod::kDATS, s, 5, a);
      INFO(r.BriefReport());
      CHECK(std::abs(r.value - best) <= 1e-6 * best);
      // The same seed repeats the search exactly.
      CHECK(FitBy(Fitter::kNlopt, ClsMethod::kDATS, s, 5, a).x == r.x);
    }
  }
}

TEST_CASE("an objective's exception keeps its message through NLopt", "[fit][nlopt]") {
  struct Throwing final : Objective {
    int dimension() const override { return 1; }
    std::string name() const override { return "throws"; }
    double Value(const double*) const override { throw Error(ErrorCode::kFitFailed, "bad slice 7"); }
  } f;
  try {
    NloptSearch(f, Bounds{{0.0}, {1.0}}, {0.5}, NloptOptions{});
    FAIL("no exception");
  } catch (const Error& e) {
    CHECK(std::string(e.what()) == "bad slice 7");
  }
}

TEST_CASE("known maps are recovered within their statistical error", "[fit][recovery]") {
  struct Case {
    ClsMethod method;
    std::vector<double> truth;
  };
  const Case cases[] = {{ClsMethod::kTS, {1.8}},
                        {ClsMethod::kPS, {0.6, -0.4}},
                        {ClsMethod::kDATS, {1.5, 0.9}},
                        // |b| large enough that s_b is identifiable at gamma 0.2.
                        {ClsMethod::kDAPS, {0.7, -1.5, 1.2, -0.8}}};
  for (const Case& c : cases) {
    DYNAMIC_SECTION(ClsMethodName(c.method)) {
      const int n = 100000;
      const ConfidenceSlice s = test::SimulateConfidences(n, 21, 0.5, [&](double l, double z) {
        ClassificationCalibrator k;
        k.method = c.method;
        k.params = c.truth;
        k.gamma = 0.2;
        const double p = k.Apply(l, z);
        return std::log(p / (1 - p));
      });
      const FitResult r = FitBy(Fitter::kCeres, c.method, s, 0);
      const auto f = MakeConfidenceObjective(c.method, ConfidenceLoss::kNll, s, 0.2);
      const auto se = StandardErrors(*f, r.x, n);
      for (size_t j = 0; j < c.truth.size(); ++j) {
        INFO("parameter " << ParameterNames(c.method)[j] << ": " << r.x[j] << " vs " << c.truth[j]
                          << ", se " << se[j]);
        CHECK(std::abs(r.x[j] - c.truth[j]) <= 4 * se[j]);
        CHECK(se[j] < 0.2 * std::max(0.5, std::abs(c.truth[j])));  // the test has power
      }
    }
  }
}

namespace {

// Three classes with their own temperatures; every row in sample i / 10.
Detections ClasswiseData(int n, const std::vector<double>& temps, std::uint64_t seed) {
  Rng rng(seed);
  Detections d;
  d.class_names = {"car", "truck", "bus"};
  d.sample.resize(n);
  d.label.resize(n);
  d.logit.resize(n);
  d.matched.resize(n);
  d.center_dist.resize(n);
  d.density = Eigen::ArrayXd(n);
  for (int i = 0; i < n; ++i) {
    d.sample(i) = i / 10;
    d.label(i) = i % 3 == 2 && rng.Uniform() < 0.9 ? 0 : i % 3;  // bus is rare
    d.logit(i) = rng.Normal(0.0, 2.5);
    const double p = math::Sigmoid(d.logit(i) / temps[static_cast<size_t>(d.label(i))]);
    d.matched(i) = rng.Uniform() < p ? 1 : 0;
    d.center_dist(i) = d.matched(i) ? 0.5 : std::nan("");
    (*d.density)(i) = rng.Uniform();
  }
  return d;
}

}  // namespace

TEST_CASE("class-wise fits recover each class's temperature", "[fit][recovery]") {
  const std::vector<double> temps = {2.5, 1.2, 0.7};
  const Detections d = ClasswiseData(60000, temps, 4);
  ClassificationFitOptions o;
  o.method = ClsMethod::kTS;
  o.scope = Scope::kClasswise;
  o.thresholds = {0.0};
  o.fitter = Fitter::kCeres;
  const Artefact a = FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{});
  REQUIRE(a.fits.size() == 1);
  const ThresholdFit& f = a.fits[0];
  for (int c = 0; c < 3; ++c) {
    ConfidenceSlice s;
    std::vector<double> l, y;
    for (Eigen::Index i = 0; i < d.size(); ++i) {
      if (d.label(i) == c) {
        l.push_back(d.logit(i));
        y.push_back(d.matched(i));
      }
    }
    s.logit = Eigen::Map<Eigen::ArrayXd>(l.data(), static_cast<Eigen::Index>(l.size()));
    s.y = Eigen::Map<Eigen::ArrayXd>(y.data(), static_cast<Eigen::Index>(y.size()));
    s.z = Eigen::ArrayXd::Zero(s.logit.size());
    const auto obj = MakeConfidenceObjective(ClsMethod::kTS, ConfidenceLoss::kNll, s, 0.2);
    const double t_hat = std::get<ClassificationCalibrator>(f.classes[static_cast<size_t>(c)].set).params[0];
    const double se = StandardErrors(*obj, {t_hat}, static_cast<double>(l.size()))[0];
    INFO(d.class_names[static_cast<size_t>(c)] << ": " << t_hat << " vs " << temps[static_cast<size_t>(c)] << " se " << se);
    CHECK(std::abs(t_hat - temps[static_cast<size_t>(c)]) <= 4 * se);
    CHECK_FALSE(f.classes[static_cast<size_t>(c)].fallback);
    CHECK(f.classes[static_cast<size_t>(c)].n == static_cast<std::int64_t>(l.size()));
  }
  // The global temperature lies between the class extremes.
  CHECK(Cls(f.global).params[0] > 0.7);
  CHECK(Cls(f.global).params[0] < 2.5);
}

TEST_CASE("small classes fall back to the global parameters", "[fit]") {
  const Detections d = ClasswiseData(3000, {2.0, 1.0, 1.0}, 5);
  ClassificationFitOptions o;
  o.method = ClsMethod::kPS;
  o.scope = Scope::kClasswise;
  o.thresholds = {0.0, 0.5};
  o.fitter = Fitter::kCeres;
  o.min_class_samples = 150;  // bus has about 100 rows
  const Artefact a = FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{});
  for (const auto& f : a.fits) {
    CHECK(f.classes[2].fallback);
    CHECK(Cls(f.classes[2].set).params == Cls(f.global).params);
    CHECK_FALSE(f.classes[2].fit);
    CHECK_FALSE(f.classes[0].fallback);
    CHECK(Cls(f.classes[0].set).params != Cls(f.global).params);
  }
}

TEST_CASE("fits are reproducible and independent of threads", "[fit][determinism]") {
  const Detections d = ClasswiseData(4000, {2.0, 1.0, 0.8}, 6);
  for (ClsMethod m : {ClsMethod::kDATS, ClsMethod::kDAIR}) {
    DYNAMIC_SECTION(ClsMethodName(m)) {
      ClassificationFitOptions o;
      o.method = m;
      o.scope = Scope::kClasswise;
      o.thresholds = {0.05, 0.3};
      o.seed = 3;
      o.fitter = Fitter::kDe;
      o.de.updating = DeUpdating::kDeferred;
      o.de.threads = 1;
      const Artefact a = FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{});
      o.de.threads = 2;
      o.parallel_thresholds = false;
      const Artefact b = FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{});
      for (size_t k = 0; k < a.fits.size(); ++k) {
        CHECK(Cls(a.fits[k].global).params == Cls(b.fits[k].global).params);
        CHECK(Cls(a.fits[k].global).isotonic.y == Cls(b.fits[k].global).isotonic.y);
        for (size_t c = 0; c < 3; ++c)
          CHECK(Cls(a.fits[k].classes[c].set).params == Cls(b.fits[k].classes[c].set).params);
      }
    }
  }
}

namespace {

// The objective with Value only: Objective::ValueUnlessAbove's default, the
// energy of every trial in full.
class ValuesInFull : public Objective {
 public:
  explicit ValuesInFull(const Objective& f) : f_(f) {}
  int dimension() const override { return f_.dimension(); }
  std::string name() const override { return f_.name(); }
  double Value(const double* x) const override { return f_.Value(x); }

 protected:
  const Objective& f_;
};

// The objective's own ValueUnlessAbove, counting the calls that returned
// something other than the value (the trials it stopped early).
class CountingCuts final : public ValuesInFull {
 public:
  using ValuesInFull::ValuesInFull;
  double ValueUnlessAbove(const double* x, double bound) const override {
    const double got = f_.ValueUnlessAbove(x, bound);
    if (got != f_.Value(x)) ++cuts;
    return got;
  }
  mutable std::atomic<int> cuts{0};
};

}  // namespace

TEST_CASE("DE keeps the same trials when the objective stops rejected ones early", "[fit][de]") {
  // The confidence objectives stop a trial's pass once a partial mean passes
  // its target's energy; DE must then keep and drop exactly the trials it
  // keeps and drops with every energy in full: the same result, bit for bit.
  const ConfidenceSlice s = test::SimulateConfidences(3000, 77, 0.5, [](double l, double z) { return 0.7 * l - 0.3 + 0.4 * z; });
  for (ClsMethod m : {ClsMethod::kPS, ClsMethod::kDAPS}) {
    for (ConfidenceLoss loss : {ConfidenceLoss::kNll, ConfidenceLoss::kBrier}) {
      for (DeUpdating updating : {DeUpdating::kImmediate, DeUpdating::kDeferred}) {
        INFO(ClsMethodName(m) << " " << ConfidenceLossName(loss) << " " << DeUpdatingName(updating));
        const auto objective = MakeConfidenceObjective(m, loss, s, 0.2);
        DeOptions de;
        de.seed = 11;
        de.updating = updating;
        de.polish = false;
        const Bounds bounds = DefaultClassificationBounds(m);
        const CountingCuts cut(*objective);
        const FitResult a = DifferentialEvolution(cut, bounds, de);
        const FitResult b = DifferentialEvolution(ValuesInFull(*objective), bounds, de);
        CHECK(a.x == b.x);
        CHECK(a.value == b.value);
        CHECK(a.evaluations == b.evaluations);
        CHECK(a.generations == b.generations);
        CHECK(a.accepted_trials == b.accepted_trials);
        // The early stop did happen: about half the trials are rejected.
        CHECK(cut.cuts > a.evaluations / 10);
      }
    }
  }
}

TEST_CASE("fits that cannot run fail clearly", "[fit]") {
  Detections d = ClasswiseData(500, {2.0, 1.0, 1.0}, 7);
  ClassificationFitOptions o;
  o.method = ClsMethod::kTS;
  o.thresholds = {0.9999999};
  try {
    FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{});
    FAIL("fitted an empty threshold");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kFitFailed);
    CHECK(std::string(e.what()).find("--thresholds") != std::string::npos);
  }
  o.method = ClsMethod::kDATS;
  o.thresholds = {0.1};
  d.density.reset();
  try {
    FitClassificationArtefact(d, test::AllRows(d), o, ArtefactInput{"x.h5", "", "calib", 0.4, 0});
    FAIL("fitted DA-TS without density");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    CHECK(std::string(e.what()).find("density") != std::string::npos);
  }
  o.method = ClsMethod::kDAIR;
  o.fitter = Fitter::kCeres;
  std::string why;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why.find("de or nlopt") != std::string::npos);
}

TEST_CASE("DA-IR improves on IR where density carries information", "[fit]") {
  // Outcomes depend on the density as well as the logit.
  const int n = 8000;
  Rng rng(9);
  Detections d;
  d.class_names = {"car"};
  d.sample.resize(n);
  d.label = Eigen::ArrayXi::Zero(n);
  d.logit.resize(n);
  d.matched.resize(n);
  d.center_dist = Eigen::ArrayXd::Constant(n, 0.5);
  d.density = Eigen::ArrayXd(n);
  for (int i = 0; i < n; ++i) {
    d.sample(i) = i;
    d.logit(i) = rng.Normal(0, 1.5);
    (*d.density)(i) = rng.Uniform();
    d.matched(i) = rng.Uniform() < math::Sigmoid(d.logit(i) + 3 * ((*d.density)(i) - 0.5)) ? 1 : 0;
  }
  ClassificationFitOptions o;
  o.thresholds = {0.0};
  o.method = ClsMethod::kIR;
  const double ir = FitClassificationArtefact(d, test::AllRows(d), o, {}).fits[0].fit.objective_value;
  o.method = ClsMethod::kDAIR;
  const Artefact dair = FitClassificationArtefact(d, test::AllRows(d), o, {});
  CHECK(dair.fits[0].fit.objective_value < ir - 0.02);
  CHECK(Cls(dair.fits[0].global).params[1] > 0.0);  // weight on density is positive
}
