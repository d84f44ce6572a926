// gda against scikit-learn and numpy (tests/golden/density/gaussian.json):
// the ML mean and covariance with DDU's jitter, the log-densities of
// GaussianMixture.score_samples with those parameters, and section 13's
// priors, marginal, quantiles and normalised density.
#include <catch2/catch.hpp>

#include "calib/density/gda.hpp"
#include "calib/kernels/density_kernels.hpp"
#include "calib/error.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using calib::test::DensityFixture;
using calib::test::RelativelyClose;

namespace {

struct GaussianCase {
  nlohmann::json doc = DensityFixture("gaussian.json");
  RowMatrixXf train = test::MatrixF(doc["train"]["query"]);
  std::vector<int> train_label = test::Labels(doc["train"]["label"]);
  RowMatrixXf held = test::MatrixF(doc["test"]["query"]);
  std::vector<int> held_label = test::Labels(doc["test"]["label"]);

  DensityModel Fit(const std::string& normalize = "marginal") const {
    const auto request = test::Request("gda", {{"min_class_samples", "1"}, {"normalize", normalize}});
    return FitDensityModel(FeatureView(train), train_label, request);
  }
};

}  // namespace

TEST_CASE("gda: the ML mean and covariance (divisor N) and DDU's jitter, as numpy", "[density][gda]") {
  const GaussianCase g;
  const DensityModel model = g.Fit();
  REQUIRE(model.num_classes() == 3);
  for (int c = 0; c < 3; ++c) {
    const auto& expected = g.doc["classes"][static_cast<size_t>(c)];
    const ClassModel& cm = model.classes[static_cast<size_t>(c)];
    CHECK(cm.samples == expected["samples"].get<Eigen::Index>());
    CHECK_FALSE(cm.fallback);
    REQUIRE(cm.notes.size() == 1);
    CHECK(cm.notes[0].name == "jitter");
    CHECK(cm.notes[0].value == expected["jitter"].get<double>());
    const density::ParameterSet p = cm.density->Parameters();
    const NamedArray& mean = p.Get("means", {1, 6}, "test");
    const NamedArray& cov = p.Get("covariances", {1, 6, 6}, "test");
    for (int j = 0; j < 6; ++j) CHECK(RelativelyClose(mean.values(j), expected["mean"][j].get<double>(), 1e-12));
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        const double want = expected["covariance"][i][j].get<double>();
        CHECK(std::abs(cov.values(i * 6 + j) - want) <= 1e-12 * std::max(1.0, std::abs(want)));
      }
  }
  // Class 2's fifth feature is constant: the covariance is singular, and the
  // first jitter of the schedule that gives a factor is DBL_MIN.
  CHECK(model.classes[2].notes[0].value == std::numeric_limits<double>::min());
}

TEST_CASE("gda: log-densities equal GaussianMixture.score_samples to 1e-9", "[density][gda]") {
  const GaussianCase g;
  const DensityModel model = g.Fit();
  const RowMatrixXd log_q = ClassLogDensities(model, FeatureView(g.held));
  for (int c = 0; c < 3; ++c) {
    const auto& expected = g.doc["classes"][static_cast<size_t>(c)]["test_log_density"];
    for (Eigen::Index i = 0; i < log_q.rows(); ++i) {
      INFO("class " << c << " row " << i);
      CHECK(RelativelyClose(log_q(i, c), test::NumberOrMinusInf(expected[static_cast<size_t>(i)]), 1e-9));
    }
  }
}

TEST_CASE("priors, marginal, quantiles and normalised density equal numpy's section 13", "[density][gda]") {
  const GaussianCase g;
  const DensityModel model = g.Fit();
  for (int c = 0; c < 3; ++c) {
    const ClassModel& cm = model.classes[static_cast<size_t>(c)];
    CHECK(RelativelyClose(cm.log_prior, g.doc["log_prior"][c].get<double>(), 1e-15));
    CHECK(RelativelyClose(cm.quantiles.lo, g.doc["quantiles_marginal"][c][0].get<double>(), 1e-10));
    CHECK(RelativelyClose(cm.quantiles.hi, g.doc["quantiles_marginal"][c][1].get<double>(), 1e-10));
  }
  const Eigen::VectorXd marginal = MarginalLogDensity(model, FeatureView(g.held));
  const Eigen::VectorXd density = NormalizedDensity(model, FeatureView(g.held), g.held_label);
  const auto& want_marginal = g.doc["test_marginal"];
  const auto& want_density = g.doc["density_marginal"];
  int inside = 0;
  for (Eigen::Index i = 0; i < marginal.size(); ++i) {
    INFO("row " << i);
    CHECK(RelativelyClose(marginal(i), want_marginal[static_cast<size_t>(i)].get<double>(), 1e-10));
    CHECK(std::abs(density(i) - want_density[static_cast<size_t>(i)].get<double>()) <= 1e-9);
    inside += density(i) > 0 && density(i) < 1;
  }
  CHECK(inside >= 30);  // most near queries are inside (0, 1), so the clip is not all that is tested

  const DensityModel by_class = g.Fit("class");
  const Eigen::VectorXd own = NormalizedDensity(by_class, FeatureView(g.held), g.held_label);
  for (int c = 0; c < 3; ++c) {
    CHECK(RelativelyClose(by_class.classes[static_cast<size_t>(c)].quantiles.lo,
                          g.doc["quantiles_class"][c][0].get<double>(), 1e-10));
  }
  for (Eigen::Index i = 0; i < own.size(); ++i) {
    CHECK(std::abs(own(i) - g.doc["density_class"][static_cast<size_t>(i)].get<double>()) <= 1e-9);
  }
}

TEST_CASE("LinearQuantile is numpy.quantile's default", "[density]") {
  const GaussianCase g;
  for (const auto& c : g.doc["linear_quantile_cases"]) {
    std::vector<double> values = c["values"].get<std::vector<double>>();
    for (size_t k = 0; k < c["q"].size(); ++k) {
      std::vector<double> copy = values;
      INFO("n = " << values.size() << ", q = " << c["q"][k].get<double>());
      CHECK(LinearQuantile(copy, c["q"][k].get<double>()) == c["expected"][k].get<double>());
    }
  }
  // By hand: n = 5, q = 0.3: index 1.2 between 20 and 30, 20 + 0.2 * 10.
  std::vector<double> five = {50, 10, 40, 20, 30};
  CHECK(LinearQuantile(five, 0.3) == Approx(22.0).epsilon(1e-15));
}

TEST_CASE("DDU's jitter schedule: 0, DBL_MIN, then 1e-308 ... 1e-1", "[density][gda]") {
  const auto s = JitterSchedule();
  REQUIRE(s.size() == 310);
  CHECK(s[0] == 0.0);
  CHECK(s[1] == std::numeric_limits<double>::min());
  CHECK(s[2] == 1e-308);
  CHECK(s[310 - 1] == 0.1);
  CHECK(s[302] == 1e-8);
  // A matrix with a zero pivot needs DBL_MIN, a negative eigenvalue of -1e-9
  // needs the first power of ten above it that makes a factor: 1e-8
  // (1e-9 itself leaves a zero pivot).
  Eigen::MatrixXd singular = Eigen::MatrixXd::Identity(3, 3);
  singular(2, 2) = 0;
  CHECK(FirstWorkingJitter(singular) == 1u);
  Eigen::MatrixXd negative = Eigen::MatrixXd::Identity(3, 3);
  negative(1, 1) = -1e-9;
  CHECK(FirstWorkingJitter(negative) == 302u);
}

TEST_CASE("the quadratic-form pass of every instruction set equals a plain double loop", "[density][kernels]") {
  // Sizes around the passes' blocks (8 lanes, 32-column blocks, 4-row tiles).
  for (const std::size_t d : {1u, 3u, 8u, 31u, 33u, 70u}) {
    Rng rng(d);
    const std::size_t stride = kernels::QuadraticFormStride(d), rows = 11;
    std::vector<double> x(rows * d), mu(d), u_copy(d * d, 0.0);
    for (std::size_t k = 0; k < d; ++k)
      for (std::size_t j = k; j < d; ++j) u_copy[k * d + j] = rng.Normal();
    for (auto& v : x) v = rng.Normal() * 3;
    for (auto& v : mu) v = rng.Normal();
    std::vector<double> want(rows, 0.0);
    for (std::size_t i = 0; i < rows; ++i)
      for (std::size_t j = 0; j < d; ++j) {
        double y = 0;
        for (std::size_t k = 0; k <= j; ++k) y += (x[i * d + k] - mu[k]) * u_copy[k * d + j];
        want[i] += y * y;
      }
    for (const kernels::DensityKernelTable* t : kernels::AvailableDensityKernels()) {
      // U in the pass's layout, at a 64-byte boundary.
      std::vector<double> buffer(d * stride + 8, 0.0);
      double* u = buffer.data();
      while (reinterpret_cast<std::uintptr_t>(u) % 64 != 0) ++u;
      for (std::size_t k = 0; k < d; ++k)
        for (std::size_t j = 0; j < stride; ++j) u[k * stride + j] = j < d ? u_copy[k * d + j] : 0.0;
      std::vector<double> out(rows);
      t->upper_quadratic_forms(x.data(), rows, d, mu.data(), u, stride, out.data());
      for (std::size_t i = 0; i < rows; ++i) {
        INFO(t->isa << ", d " << d << ", row " << i);
        CHECK(std::abs(out[i] - want[i]) <= 1e-13 * want[i]);
      }
    }
  }
}

TEST_CASE("the flow's passes of every instruction set: products and log-scales", "[density][kernels]") {
  Rng rng(4);
  // C (m x n) = A (m x k) B (k x n) with leading dimensions wider than the
  // shapes, n beyond whole batches and blocks, m beyond whole tiles.
  const std::size_t m = 7, n = 45, k = 13, lda = 16, ldb = 50, ldc = 47;
  std::vector<double> a(m * lda), b(k * ldb), c0(m * ldc);
  for (auto& v : a) v = rng.Normal();
  for (auto& v : b) v = rng.Normal();
  for (auto& v : c0) v = rng.Normal();
  std::vector<double> raw(37);
  for (auto& v : raw) v = rng.Normal() * 3;
  for (const kernels::DensityKernelTable* t : kernels::AvailableDensityKernels()) {
    for (const bool accumulate : {false, true}) {
      std::vector<double> c = c0;
      t->matrix_product(m, n, k, a.data(), lda, b.data(), ldb, c.data(), ldc, accumulate);
      for (std::size_t i = 0; i < m; ++i)
        for (std::size_t j = 0; j < ldc; ++j) {
          INFO(t->isa << " accumulate " << accumulate << " C(" << i << ", " << j << ")");
          if (j >= n) {
            CHECK(c[i * ldc + j] == c0[i * ldc + j]);  // beyond n: untouched
            continue;
          }
          double want = accumulate ? c0[i * ldc + j] : 0.0, size = std::abs(want);
          for (std::size_t q = 0; q < k; ++q) {
            want += a[i * lda + q] * b[q * ldb + j];
            size += std::abs(a[i * lda + q] * b[q * ldb + j]);
          }
          CHECK(std::abs(c[i * ldc + j] - want) <= 1e-14 * size);
        }
    }
    for (const bool tanh : {true, false}) {
      std::vector<double> s = raw, scale(raw.size());
      t->log_scales(s.data(), s.size(), tanh, scale.data());
      for (std::size_t i = 0; i < raw.size(); ++i) {
        const double want = tanh ? std::tanh(raw[i]) : raw[i];
        INFO(t->isa << " tanh " << tanh << " value " << raw[i]);
        CHECK(std::abs(s[i] - want) <= 4e-16 * std::max(1.0, std::abs(want)));
        CHECK(std::abs(scale[i] - std::exp(s[i])) <= 4e-16 * std::exp(s[i]));
      }
    }
  }
}
