// The RealNVP flow against PyTorch (tests/golden/density/flow.json): the
// log-density of the same weights, the batch loss and its gradient by every
// parameter (autograd), and the parameters after three Adam steps; then
// properties of training: the same bits at 1 and 2 threads, and a better
// held-out likelihood than gda on features no Gaussian fits.
#include <catch2/catch.hpp>
#include <tbb/task_arena.h>

#include <cmath>

#include "calib/density/flow_training.hpp"
#include "calib/density/real_nvp.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using calib::test::DensityFixture;
using calib::test::RelativelyClose;

namespace {

// The fixture's named arrays into calib's flat layout.
Eigen::VectorXd Flatten(const nlohmann::json& p, const RealNvpShape& s) {
  Eigen::VectorXd flat(s.parameter_count());
  Eigen::Index at = 0;
  for (int k = 0; k < s.blocks; ++k) {
    for (const char* name : {"w1", "b1", "w2", "b2"}) {
      const auto& a = p[name][static_cast<size_t>(k)];
      if (a[0].is_array()) {
        for (const auto& row : a)
          for (const auto& v : row) flat(at++) = v.get<double>();
      } else {
        for (const auto& v : a) flat(at++) = v.get<double>();
      }
    }
  }
  for (const char* name : {"loc", "log_sd"})
    for (const auto& v : p[name]) flat(at++) = v.get<double>();
  REQUIRE(at == flat.size());
  return flat;
}

struct FlowCase {
  nlohmann::json doc = DensityFixture("flow.json");
  RealNvpShape shape = [this] {
    RealNvpShape s;
    s.dims = doc["dims"].get<int>();
    s.blocks = doc["blocks"].get<int>();
    s.hidden = doc["hidden"].get<int>();
    return s;
  }();
  RealNvp flow{shape, test::Vector(doc["input_mean"]), test::Vector(doc["input_scale"]),
               Flatten(doc["parameters"], shape)};
  RowMatrixXd train = test::Matrix(doc["train"]);
};

void CheckClose(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tol) {
  REQUIRE(a.size() == b.size());
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    INFO("parameter " << i);
    CHECK(std::abs(a(i) - b(i)) <= tol * std::max(1.0, std::abs(b(i))));
  }
}

}  // namespace

TEST_CASE("flow: the log-density of PyTorch's RealNVP with the same weights", "[density][flow]") {
  const FlowCase f;
  const RowMatrixXd held = test::Matrix(f.doc["held_out"]);
  Eigen::VectorXd log_q(held.rows());
  f.flow.LogDensity(held.data(), held.rows(), log_q.data());
  for (Eigen::Index i = 0; i < held.rows(); ++i) {
    CHECK(std::abs(log_q(i) - f.doc["held_out_log_prob"][static_cast<size_t>(i)].get<double>()) < 1e-5);
    CHECK(RelativelyClose(log_q(i), f.doc["held_out_log_prob"][static_cast<size_t>(i)].get<double>(), 1e-12));
  }
}

TEST_CASE("flow: the batch loss and its analytic gradient equal PyTorch's autograd", "[density][flow]") {
  const FlowCase f;
  Eigen::VectorXd gradient;
  const double loss = BatchLoss()(f.flow, f.train.data(), 16, gradient);
  CHECK(RelativelyClose(loss, f.doc["batch_loss"].get<double>(), 1e-12));
  CheckClose(gradient, Flatten(f.doc["batch_gradient"], f.shape), 1e-11);
}

TEST_CASE("flow: three Adam steps as torch.optim.Adam", "[density][flow]") {
  FlowCase f;
  Adam adam(f.flow.parameters().size(), FlowTrainingOptions{});
  Eigen::VectorXd gradient;
  for (const auto& step : f.doc["adam"]["steps"]) {
    const int begin = step["rows"][0].get<int>(), end = step["rows"][1].get<int>();
    BatchLoss()(f.flow, f.train.row(begin).data(), end - begin, gradient);
    adam.Step(f.flow.mutable_parameters(), gradient, step["lr"].get<double>());
  }
  CheckClose(f.flow.parameters(), Flatten(f.doc["adam"]["parameters"], f.shape), 1e-10);
}

namespace {

// Two interleaved half-moons with noise in 4 dimensions (the last two a
// sheared copy): far from any one Gaussian.
RowMatrixXf Moons(int n, std::uint64_t seed) {
  Rng rng(seed);
  RowMatrixXf x(n, 4);
  for (int i = 0; i < n; ++i) {
    const double t = rng.Uniform(0, 3.14159265358979);
    const bool upper = i % 2 == 0;
    const double a = upper ? std::cos(t) : 1 - std::cos(t);
    const double b = upper ? std::sin(t) : 0.5 - std::sin(t);
    x(i, 0) = static_cast<float>(a + 0.05 * rng.Normal());
    x(i, 1) = static_cast<float>(b + 0.05 * rng.Normal());
    x(i, 2) = static_cast<float>(a * b + 0.05 * rng.Normal());
    x(i, 3) = static_cast<float>(b * b - a + 0.05 * rng.Normal());
  }
  return x;
}

double HeldOutMean(const DensityModel& m, const RowMatrixXf& held) {
  return ClassLogDensities(m, FeatureView(held)).col(0).mean();
}

}  // namespace

TEST_CASE("flow: on non-Gaussian features its held-out log-likelihood beats gda's", "[density][flow]") {
  const RowMatrixXf train = Moons(2000, 1), held = Moons(1000, 2);
  const std::vector<int> labels(2000, 0);
  const DensityModel gda = FitDensityModel(FeatureView(train), labels, test::Request("gda"));
  const DensityModel flow = FitDensityModel(
      FeatureView(train), labels,
      test::Request("flow", {{"blocks", "8"}, {"hidden", "32"}, {"epochs", "40"}, {"batch_size", "128"},
                             {"learning_rate", "3e-3"}}));
  const double gda_ll = HeldOutMean(gda, held), flow_ll = HeldOutMean(flow, held);
  INFO("held-out mean log-likelihood: gda " << gda_ll << ", flow " << flow_ll);
  // Margin: at least 1 nat per query (the data's curvature against one
  // Gaussian's ellipse; measured 2026-12-22: see the INFO line on failure).
  CHECK(flow_ll > gda_ll + 1.0);
}

TEST_CASE("flow: the same seed gives the same bits at 1 and 2 threads", "[density][flow]") {
  const RowMatrixXf train = Moons(700, 3);
  std::vector<int> labels(700);
  for (int i = 0; i < 700; ++i) labels[static_cast<size_t>(i)] = i % 3 == 0 ? 1 : 0;
  const auto request = test::Request("flow", {{"blocks", "4"}, {"epochs", "3"}, {"batch_size", "200"},
                                              {"min_class_samples", "2"}}, 9);
  auto fit_with = [&](int threads) {
    tbb::task_arena arena(threads);
    DensityModel m;
    arena.execute([&] { m = FitDensityModel(FeatureView(train), labels, request); });
    return m;
  };
  const DensityModel one = fit_with(1), two = fit_with(2);
  for (int c = 0; c < 2; ++c) {
    const density::ParameterSet a = one.classes[static_cast<size_t>(c)].density->Parameters();
    const density::ParameterSet b = two.classes[static_cast<size_t>(c)].density->Parameters();
    for (size_t k = 0; k < a.arrays.size(); ++k) {
      INFO("class " << c << ", array " << a.arrays[k].name);
      CHECK((a.arrays[k].values == b.arrays[k].values).all());
    }
    CHECK(one.classes[static_cast<size_t>(c)].quantiles.lo == two.classes[static_cast<size_t>(c)].quantiles.lo);
  }
  // A different seed trains other weights.
  auto other = request;
  other.seed = 10;
  const DensityModel three = FitDensityModel(FeatureView(train), labels, other);
  const density::ParameterSet p3 = three.classes[0].density->Parameters();
  const density::ParameterSet p1 = one.classes[0].density->Parameters();
  REQUIRE(p1.arrays[2].name == "w1");
  CHECK_FALSE((p3.arrays[2].values == p1.arrays[2].values).all());
}
