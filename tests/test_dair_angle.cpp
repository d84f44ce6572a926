// DA-IR's search over the angle of (w_s, w_d): the objective against
// scikit-learn (tests/golden/dair_angle_reference.py, data/dair_angle.json),
// the angle search reaching that script's exact minimum over the angle, the
// in-sample loss kernel on a hand case, and the trait the reduction rests on.
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/calibrators.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/objectives/confidence_objectives.hpp"
#include "calib/rng.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

json Fixture() { return test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/dair_angle.json"); }

ConfidenceSlice SliceOf(const json& f) {
  const auto l = f["logit"].get<std::vector<double>>(), z = f["z"].get<std::vector<double>>(),
             y = f["y"].get<std::vector<double>>();
  ConfidenceSlice s;
  const auto n = static_cast<Eigen::Index>(l.size());
  s.logit = Eigen::Map<const Eigen::ArrayXd>(l.data(), n);
  s.z = Eigen::Map<const Eigen::ArrayXd>(z.data(), n);
  s.y = Eigen::Map<const Eigen::ArrayXd>(y.data(), n);
  return s;
}

double Theta(const std::vector<double>& x) { return std::atan2(x[1], x[0]); }

}  // namespace

TEST_CASE("DA-IR objective equals scikit-learn's isotonic fit's clipped NLL", "[dair][golden]") {
  const json f = Fixture();
  const ConfidenceSlice slice = SliceOf(f);
  const auto objective = MakeConfidenceObjective(ClsMethod::kDAIR, ConfidenceLoss::kNll, slice, 0.2);
  for (const auto& probe : f["probes"]) {
    const double t = probe["theta"].get<double>();
    const double x[3] = {std::cos(t), std::sin(t), 0.0};
    CHECK(objective->Value(x) == Approx(probe["objective"].get<double>()).margin(1e-12));
  }
  // Any point, and the constant map: the fixture checked there that 2.5 u + 0.7 scores the same.
  for (const auto& point : f["points"])
    CHECK(objective->Value(point["params"].get<std::vector<double>>().data()) ==
          Approx(point["objective"].get<double>()).margin(1e-12));
  const double zero[3] = {0.0, 0.0, 0.0};
  CHECK(objective->Value(zero) == Approx(f["constant_map"].get<double>()).margin(1e-12));
}

TEST_CASE("DA-IR angle search reaches the exact minimum over the angle", "[dair][golden][fit]") {
  const json f = Fixture();
  const ConfidenceSlice slice = SliceOf(f);
  const double exact = f["exact_min"].get<double>();
  const auto arg = f["argmin_interval"].get<std::vector<double>>();
  ClassificationFitOptions o;
  o.method = ClsMethod::kDAIR;
  // DE at scipy's tol 0.01 stops once its energies agree to 1 %, short of a
  // best interval 1.2e-4 rad wide (0.4819 here); a tight tol runs it until
  // the population shares one flat piece of the objective.
  o.de.tol = 1e-9;
  for (Fitter fitter : {Fitter::kDe, Fitter::kNlopt}) {
    DYNAMIC_SECTION(FitterName(fitter)) {
      o.fitter = fitter;
      const FitResult r = FitConfidenceMap(o, slice, 7);
      REQUIRE(r.x.size() == 3);
      // The canonical point of the angle: (cos theta, sin theta, 0).
      CHECK(std::hypot(r.x[0], r.x[1]) == Approx(1.0).epsilon(1e-15));
      CHECK(r.x[2] == 0.0);
      CHECK(r.value == Approx(exact).margin(1e-12));
      CHECK(Theta(r.x) >= arg[0] - 1e-12);
      CHECK(Theta(r.x) <= arg[1] + 1e-12);
    }
  }
  // The full three-parameter search cannot go below the minimum over the angle.
  o.fitter = Fitter::kDe;
  o.feature_search = FeatureSearch::kFull;
  CHECK(FitConfidenceMap(o, slice, 7).value >= exact - 1e-12);
}

TEST_CASE("DA-IR angle search keeps to user bounds", "[dair][golden][fit]") {
  const json f = Fixture();
  const ConfidenceSlice slice = SliceOf(f);
  const json& box = f["restricted"]["bounds"];
  ClassificationFitOptions o;
  o.method = ClsMethod::kDAIR;
  for (const auto& [name, range] : box.items()) o.bounds[name] = {range[0].get<double>(), range[1].get<double>()};
  o.bounds["b"] = {0.25, 0.5};  // the intercept does not matter: it sits at the bound nearest 0
  o.de.tol = 1e-9;
  const FitResult r = FitConfidenceMap(o, slice, 7);
  CHECK(r.value == Approx(f["restricted"]["exact_min"].get<double>()).margin(1e-12));
  CHECK(r.x[0] >= 0.5);
  CHECK(r.x[0] <= 1.0);
  CHECK(r.x[1] >= -1.0);
  CHECK(r.x[1] <= -0.2);
  CHECK(r.x[2] == 0.25);
  const auto arc = f["restricted"]["theta_range"].get<std::vector<double>>();
  CHECK(Theta(r.x) >= arc[0] - 1e-12);
  CHECK(Theta(r.x) <= arc[1] + 1e-12);
}

TEST_CASE("isotonic in-sample loss interpolates a near tie at a block's top", "[dair][calibrators]") {
  // 0.5 + 5 ulp joins the group of 0.5 (less than 1e-15 above it); 0.5 + 11
  // ulp starts a new one. Groups (0.5: y 0, 1 -> 0.5) and (y 1 -> 1) are two
  // blocks; the row at 0.5 + 5 ulp lies past the first block's knot (0.5) and
  // the map interpolates it to 0.5 + 0.5 * 5 / 11 = 8 / 11.
  const double ulp = std::ldexp(1.0, -53);
  const std::vector<double> x = {0.5 + 11 * ulp, 0.5 + 5 * ulp, 0.5}, y = {1, 1, 0};
  IsotonicWorkspace w;
  const double total = IsotonicInSampleLoss(
      x, y, [](double s, double v) { return ClippedConfidenceLoss(ConfidenceLoss::kNll, s, v); }, &w);
  const double expected = std::log(2.0) + std::log(11.0 / 8.0) - std::log(1.0 - 1e-6);
  CHECK(total == Approx(expected).epsilon(1e-13));
  const IsotonicMap m = FitIsotonic(x, y);
  CHECK(m.Predict(x[1]) == Approx(8.0 / 11.0).epsilon(1e-13));
}

TEST_CASE("isotonic in-sample loss equals the fitted map's per-row loss", "[dair][calibrators]") {
  // Random features with exact ties (rounded) and the radix sort's sizes
  // (below and above its cut-over).
  Rng rng(11);
  for (int n : {7, 255, 256, 3000}) {
    std::vector<double> x(static_cast<size_t>(n)), y(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
      const double v = rng.Normal(0, 1);
      x[i] = i % 3 == 0 ? std::round(v * 20) / 20 : v;
      y[i] = rng.Uniform() < 0.5 + 0.4 * std::tanh(v) ? 1.0 : 0.0;
    }
    const IsotonicMap m = FitIsotonic(x, y);
    double per_row = 0.0;
    for (size_t i = 0; i < x.size(); ++i) per_row += ClippedConfidenceLoss(ConfidenceLoss::kBrier, m.Predict(x[i]), y[i]);
    IsotonicWorkspace w;
    CHECK(IsotonicInSampleLoss(x, y, [](double s, double v) {
            return ClippedConfidenceLoss(ConfidenceLoss::kBrier, s, v);
          }, &w) == Approx(per_row).epsilon(1e-12));
  }
}

TEST_CASE("DA-IR's feature is linear in its parameters, as its trait says", "[dair]") {
  using Map = maps::DaIrMap;
  static_assert(Map::kTraits.linear_feature_intercept == 2);
  Rng rng(5);
  for (int k = 0; k < 100; ++k) {
    const double l = rng.Normal(0, 2), z = rng.Normal(0, 1);
    const double p[3] = {rng.Uniform(), rng.Normal(0, 1), rng.Normal(0, 1)};
    const double e0[3] = {1, 0, 0}, e1[3] = {0, 1, 0};
    const double f0 = Map::Feature(e0, l, z), f1 = Map::Feature(e1, l, z);
    CHECK(f0 == maps::Sigmoid(l));
    CHECK(f1 == z);
    CHECK(Map::Feature(p, l, z) == p[0] * f0 + p[1] * f1 + p[2]);
  }
}
