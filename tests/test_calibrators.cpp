// Calibrator maps on hand cases, analytic gradients against finite
// differences, and IR / DA-IR against scikit-learn golden predictions.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <random>

#include "calib/calibrators.hpp"
#include "calib/density.hpp"
#include "calib/math.hpp"
#include "calib/objectives/confidence_objectives.hpp"
#include "calib/rng.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

TEST_CASE("isotonic regression pools violators and interpolates", "[calibrators][ir]") {
  // y = 0, 1, 0, 1 at x = 1..4: (1, 0) pool to 0.5 at x = 2, 3.
  const std::vector<double> x = {1, 2, 3, 4}, y = {0, 1, 0, 1};
  const IsotonicMap m = FitIsotonic(x, y);
  CHECK(m.Predict(1) == 0.0);
  CHECK(m.Predict(2) == 0.5);
  CHECK(m.Predict(3) == 0.5);
  CHECK(m.Predict(4) == 1.0);
  CHECK(m.Predict(1.5) == Approx(0.25));  // halfway between (1, 0) and (2, 0.5)
  CHECK(m.Predict(3.5) == Approx(0.75));
  CHECK(m.Predict(-10) == 0.0);  // clipped to the fitted range
  CHECK(m.Predict(10) == 1.0);
  // Ties in x are pooled first: x = 1 (y 0, 1) -> 0.5, then x = 2 (y 0) violates -> 1/3.
  const IsotonicMap t = FitIsotonic(std::vector<double>{1, 1, 2}, std::vector<double>{0, 1, 0});
  CHECK(t.Predict(1) == Approx(1.0 / 3));
  CHECK(t.Predict(2) == Approx(1.0 / 3));
  // Values within 1e-15 of the first of a group are ties, as in scikit-learn
  // (which predicts 0.5 at 0.1 here).
  const IsotonicMap near = FitIsotonic(std::vector<double>{0.1, 0.1 + 3e-16, 0.9}, std::vector<double>{0, 1, 1});
  CHECK(near.Predict(0.1) == 0.5);
}

TEST_CASE("histogram binning uses equal-mass bins", "[calibrators][hb]") {
  // Eight confidences, four bins of two: inner edges at sorted positions 2, 4, 6.
  const std::vector<double> p = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8};
  const std::vector<double> y = {0, 0, 0, 1, 1, 0, 1, 1};
  const HistogramMap h = FitHistogram(p, y, 4);
  CHECK(h.edges == std::vector<double>{0.3, 0.5, 0.7});
  CHECK(h.values == std::vector<double>{0.0, 0.5, 0.5, 1.0});
  CHECK(h.Predict(0.0) == 0.0);
  CHECK(h.Predict(0.3) == 0.5);  // an edge belongs to the bin above it
  CHECK(h.Predict(0.99) == 1.0);
  // Tied confidences leave a bin empty; it takes the value below it.
  const HistogramMap tied = FitHistogram(std::vector<double>{0.5, 0.5, 0.5, 0.9},
                                         std::vector<double>{1, 0, 0, 1}, 3);
  CHECK(tied.values.size() == 3);
  CHECK(tied.values[0] == tied.values[1]);
}

TEST_CASE("histogram edges are the order statistics a full sort gives", "[calibrators][hb]") {
  // The edges are selected in place (nth_element); the reference here sorts
  // all of p and reads positions ceil(k n / bins), as DESIGN section 4 says.
  std::mt19937_64 rng(7);
  for (const size_t n : {1, 2, 3, 7, 15, 16, 100, 1001, 20000}) {
    for (const int bins : {1, 2, 3, 10, 15, 40}) {
      std::vector<double> p(n), y(n);
      // Ties on a coarse grid as well as distinct values.
      for (size_t i = 0; i < n; ++i) {
        p[i] = (i % 3 == 0) ? std::floor(std::uniform_real_distribution<double>(0, 8)(rng)) / 8
                            : std::uniform_real_distribution<double>(0, 1)(rng);
        y[i] = static_cast<double>(i % 2);
      }
      std::vector<double> sorted = p;
      std::sort(sorted.begin(), sorted.end());
      std::vector<double> expected;
      for (int k = 1; k < bins; ++k) {
        const auto pos = static_cast<size_t>(std::ceil(static_cast<double>(k) * static_cast<double>(n) / bins));
        expected.push_back(sorted[std::min(pos, n - 1)]);
      }
      INFO("n " << n << ", bins " << bins);
      CHECK(FitHistogram(p, y, bins).edges == expected);
    }
  }
}

TEST_CASE("parametric maps give their formulas", "[calibrators]") {
  ClassificationCalibrator c;
  c.gamma = 0.2;
  c.method = ClsMethod::kTS;
  c.params = {2.0};
  CHECK(c.Apply(3.0, 0.0) == Approx(math::Sigmoid(1.5)));
  c.method = ClsMethod::kPS;
  c.params = {0.5, -1.0};
  CHECK(c.Apply(3.0, 0.0) == Approx(math::Sigmoid(0.5)));
  c.method = ClsMethod::kDATS;
  c.params = {2.0, 0.7};
  CHECK(c.Apply(3.0, -1.3) == Approx(math::Sigmoid(3.0 / (2.0 * (1 + 0.2 * std::tanh(0.7 * -1.3))))));
  c.method = ClsMethod::kDAPS;
  c.params = {0.5, -1.0, 2.0, -0.5};
  CHECK(c.Apply(3.0, 0.4) ==
        Approx(math::Sigmoid(0.5 * 3.0 * (1 + 0.2 * std::tanh(0.8)) - 1.0 * (1 + 0.2 * std::tanh(-0.2)))));
}

TEST_CASE("method names parse in their usual spellings", "[calibrators]") {
  CHECK(ParseClsMethod("DA-TS") == ClsMethod::kDATS);
  CHECK(ParseClsMethod("dats") == ClsMethod::kDATS);
  CHECK(ParseClsMethod("da_ir") == ClsMethod::kDAIR);
  CHECK_FALSE(ParseClsMethod("XS"));
}

TEST_CASE("density standardisation uses per-class population statistics", "[density]") {
  const std::vector<int> labels = {0, 0, 0, 1, 2, 2};
  const std::vector<double> q = {0.2, 0.4, 0.6, 0.9, 0.5, 0.5};
  const DensityStandardiser s = FitDensityStandardiser(labels, q, 4);
  REQUIRE(s.per_class[0]);
  CHECK(s.per_class[0]->mu == Approx(0.4));
  CHECK(s.per_class[0]->sigma == Approx(std::sqrt(0.08 / 3)));
  CHECK(s.Z(0, 0.6) == Approx(0.2 / std::sqrt(0.08 / 3)));
  // One detection, zero spread, or none: pooled statistics.
  CHECK_FALSE(s.per_class[1]);
  CHECK_FALSE(s.per_class[2]);
  CHECK_FALSE(s.per_class[3]);
  const double mean = (0.2 + 0.4 + 0.6 + 0.9 + 0.5 + 0.5) / 6;
  CHECK(s.pooled.mu == Approx(mean));
  CHECK(s.Z(3, mean) == Approx(0.0).margin(1e-12));
}

TEST_CASE("analytic gradients match finite differences", "[objectives]") {
  Rng rng(8);
  ConfidenceSlice slice;
  const int n = 300;
  slice.logit.resize(n);
  slice.z.resize(n);
  slice.y.resize(n);
  for (int i = 0; i < n; ++i) {
    slice.logit(i) = rng.Normal(0.5, 2.0);
    slice.z(i) = rng.Normal();
    slice.y(i) = rng.Uniform() < 0.4 ? 1.0 : 0.0;
  }
  // Every smooth method of the table, at an interior point of its bounds.
  std::vector<std::pair<ClsMethod, std::vector<double>>> cases;
  for (ClsMethod m : kAllClsMethods) {
    const maps::MethodTraits& t = maps::TraitsOf(m);
    if (t.kind != maps::FitKind::kSmooth) continue;
    std::vector<double> x;
    for (int j = 0; j < t.num_params; ++j) {
      const maps::ParameterTraits& p = t.params[static_cast<size_t>(j)];
      x.push_back(p.lower + (p.upper - p.lower) * (0.07 + 0.13 * j));
    }
    cases.emplace_back(m, x);
  }
  REQUIRE(cases.size() >= 4);
  for (ConfidenceLoss loss : {ConfidenceLoss::kNll, ConfidenceLoss::kBrier}) {
    for (const auto& [method, x] : cases) {
      const auto f = MakeConfidenceObjective(method, loss, slice, 0.3);
      std::vector<double> g(x.size());
      const double v = f->ValueAndGradient(x.data(), g.data());
      CHECK(v == Approx(f->Value(x.data())).epsilon(1e-14));
      for (size_t j = 0; j < x.size(); ++j) {
        std::vector<double> up = x, down = x;
        const double h = 1e-6;
        up[j] += h;
        down[j] -= h;
        const double numeric = (f->Value(up.data()) - f->Value(down.data())) / (2 * h);
        INFO(ClsMethodName(method) << " " << ConfidenceLossName(loss) << " parameter " << j);
        CHECK(g[j] == Approx(numeric).epsilon(1e-6).margin(1e-9));
      }
    }
  }
}

TEST_CASE("the NLL objective equals the clipped metric away from the clip", "[objectives]") {
  ConfidenceSlice slice;
  slice.logit = Eigen::ArrayXd::LinSpaced(5, -3, 3);
  slice.z = Eigen::ArrayXd::Zero(5);
  slice.y.resize(5);
  slice.y << 0, 1, 0, 1, 1;
  const auto f = MakeConfidenceObjective(ClsMethod::kTS, ConfidenceLoss::kNll, slice, 0.2);
  const double T = 1.5;
  double expected = 0;
  for (int i = 0; i < 5; ++i) {
    const double s = math::Sigmoid(slice.logit(i) / T);
    expected -= slice.y(i) ? std::log(s) : std::log(1 - s);
  }
  CHECK(f->Value(&T) == Approx(expected / 5).epsilon(1e-13));
}

TEST_CASE("IR and DA-IR match scikit-learn", "[calibrators][golden]") {
  const json cases = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/isotonic_cases.json");
  for (const auto& c : cases["cases"]) {
    DYNAMIC_SECTION(c["name"].get<std::string>()) {
      const auto x = c["x"].get<std::vector<double>>(), y = c["y"].get<std::vector<double>>();
      const IsotonicMap m = FitIsotonic(x, y);
      const auto q = c["query"].get<std::vector<double>>();
      const auto e = c["expected"].get<std::vector<double>>();
      for (size_t i = 0; i < q.size(); ++i) CHECK(m.Predict(q[i]) == Approx(e[i]).margin(1e-9));
    }
  }
  for (const auto& c : cases["dair_cases"]) {
    DYNAMIC_SECTION(c["name"].get<std::string>()) {
      const auto p = c["p"].get<std::vector<double>>(), z = c["z"].get<std::vector<double>>(),
                 y = c["y"].get<std::vector<double>>(), params = c["params"].get<std::vector<double>>();
      ConfidenceSlice slice;
      const auto n = static_cast<Eigen::Index>(p.size());
      slice.logit.resize(n);
      slice.z.resize(n);
      slice.y.resize(n);
      for (Eigen::Index i = 0; i < n; ++i) {
        slice.logit(i) = std::log(p[static_cast<size_t>(i)] / (1 - p[static_cast<size_t>(i)]));
        slice.z(i) = z[static_cast<size_t>(i)];
        slice.y(i) = y[static_cast<size_t>(i)];
      }
      // Through the objective's own map (p from the logit round trip moves by
      // an ulp at most, far below the tolerance).
      const IsotonicMap m = FitIsotonicOfFeature(ClsMethod::kDAIR, slice, params.data());
      const auto qp = c["query_p"].get<std::vector<double>>(), qz = c["query_z"].get<std::vector<double>>();
      const auto e = c["expected"].get<std::vector<double>>();
      for (size_t i = 0; i < qp.size(); ++i)
        CHECK(m.Predict(params[0] * qp[i] + params[1] * qz[i] + params[2]) == Approx(e[i]).margin(1e-9));
    }
  }
}

TEST_CASE("IR and HB maps give NaN for a NaN input instead of reading outside their tables") {
  const calib::IsotonicMap iso{{0.2, 0.6}, {0.1, 0.5}};
  CHECK(std::isnan(iso.Predict(std::nan(""))));
  CHECK(iso.Predict(0.4) == Approx(0.3).epsilon(1e-15));
  const calib::HistogramMap hb{{0.5}, {0.2, 0.8}};
  CHECK(std::isnan(hb.Predict(std::nan(""))));
  CHECK(hb.Predict(0.5) == 0.8);
}
