// Differential evolution on functions with known optima, every strategy and
// initialisation, and bit-identical results for a seed at any thread count.
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include "calib/fitters/differential_evolution.hpp"
#include "calib/fitters/sobol.hpp"

using namespace calib;

namespace {

constexpr double kPi = 3.14159265358979323846;

class Function final : public Objective {
 public:
  Function(int n, std::function<double(const double*, int)> f) : n_(n), f_(std::move(f)) {}
  int dimension() const override { return n_; }
  std::string name() const override { return "test"; }
  double Value(const double* x) const override { return f_(x, n_); }

 private:
  int n_;
  std::function<double(const double*, int)> f_;
};

double Rosenbrock(const double* x, int n) {
  double s = 0;
  for (int i = 0; i + 1 < n; ++i)
    s += 100 * (x[i + 1] - x[i] * x[i]) * (x[i + 1] - x[i] * x[i]) + (1 - x[i]) * (1 - x[i]);
  return s;
}

double Rastrigin(const double* x, int n) {
  double s = 10.0 * n;
  for (int i = 0; i < n; ++i) s += x[i] * x[i] - 10 * std::cos(2 * kPi * x[i]);
  return s;
}

double Ackley(const double* x, int n) {
  double a = 0, b = 0;
  for (int i = 0; i < n; ++i) {
    a += x[i] * x[i];
    b += std::cos(2 * kPi * x[i]);
  }
  return -20 * std::exp(-0.2 * std::sqrt(a / n)) - std::exp(b / n) + 20 + std::exp(1.0);
}

Bounds Box(int n, double lo, double hi) {
  return {std::vector<double>(static_cast<size_t>(n), lo), std::vector<double>(static_cast<size_t>(n), hi)};
}

DeOptions Tight(std::uint64_t seed) {
  DeOptions o;
  o.seed = seed;
  o.tol = 0.0;
  o.atol = 1e-12;
  o.polish = false;
  return o;
}

}  // namespace

TEST_CASE("DE finds the Rosenbrock minimum in 2, 5 and 10 dimensions", "[de]") {
  // Budgets: about twice what seed 1 needs (1680, 19350, 99900 evaluations),
  // so that the test fails if the search becomes markedly less efficient.
  for (auto [n, budget] : {std::pair{2, 4000}, std::pair{5, 40000}, std::pair{10, 200000}}) {
    DYNAMIC_SECTION(n << " dimensions") {
      DeOptions o = Tight(1);
      o.maxiter = 5000;
      const FitResult r = DifferentialEvolution(Function(n, Rosenbrock), Box(n, -5, 5), o);
      INFO(r.BriefReport());
      CHECK(r.value < 1e-8);
      for (double v : r.x) CHECK(v == Approx(1.0).margin(1e-3));
      CHECK(r.evaluations <= budget);
      CHECK(r.converged);
    }
  }
}

TEST_CASE("DE finds the Rastrigin and Ackley minima", "[de]") {
  // Budgets about twice the evaluations needed: Rastrigin 1740, 12150,
  // 109650; Ackley 2340, 13125, 48000 for 2, 5 and 10 dimensions.
  const std::map<int, std::pair<int, int>> budget = {
      {2, {4000, 5000}}, {5, {25000, 27000}}, {10, {220000, 100000}}};
  for (int n : {2, 5, 10}) {
    DYNAMIC_SECTION("Rastrigin " << n) {
      DeOptions o = Tight(2);
      o.maxiter = 3000;
      const FitResult r = DifferentialEvolution(Function(n, Rastrigin), Box(n, -5.12, 5.12), o);
      INFO(r.BriefReport());
      CHECK(r.value < 1e-8);
      CHECK(r.evaluations <= budget.at(n).first);
    }
    DYNAMIC_SECTION("Ackley " << n) {
      DeOptions o = Tight(3);
      o.maxiter = 3000;
      const FitResult r = DifferentialEvolution(Function(n, Ackley), Box(n, -32.768, 32.768), o);
      INFO(r.BriefReport());
      CHECK(r.value < 1e-6);
      CHECK(r.evaluations <= budget.at(n).second);
    }
  }
}

TEST_CASE("every strategy, initialisation and updating mode reaches the optimum", "[de]") {
  for (int s = 0; s < 12; ++s) {
    const auto strategy = static_cast<DeStrategy>(s);
    for (DeInit init : {DeInit::kLatinHypercube, DeInit::kSobol, DeInit::kRandom}) {
      for (DeUpdating updating : {DeUpdating::kImmediate, DeUpdating::kDeferred}) {
        DYNAMIC_SECTION(DeStrategyName(strategy) << " " << DeInitName(init) << " "
                                                 << DeUpdatingName(updating)) {
          DeOptions o = Tight(4);
          o.strategy = strategy;
          o.init = init;
          o.updating = updating;
          o.maxiter = 3000;
          const FitResult r = DifferentialEvolution(Function(3, Rastrigin), Box(3, -5.12, 5.12), o);
          INFO(r.BriefReport());
          CHECK(r.value < 1e-6);
        }
      }
    }
  }
}

TEST_CASE("the same seed gives the same bits with 1 and 2 threads", "[de][determinism]") {
  for (int s = 0; s < 12; ++s) {
    for (DeUpdating updating : {DeUpdating::kImmediate, DeUpdating::kDeferred}) {
      DeOptions o;
      o.seed = 99;
      o.maxiter = 40;  // stop mid-search, where every bit still depends on the seed
      o.strategy = static_cast<DeStrategy>(s);
      o.updating = updating;
      o.polish = false;
      o.threads = 1;
      const Function f(4, Ackley);
      const FitResult a = DifferentialEvolution(f, Box(4, -5, 5), o);
      o.threads = 2;
      const FitResult b = DifferentialEvolution(f, Box(4, -5, 5), o);
      o.threads = 0;
      const FitResult c = DifferentialEvolution(f, Box(4, -5, 5), o);
      CHECK(a.x == b.x);
      CHECK(a.x == c.x);
      CHECK(a.value == b.value);
      CHECK(a.evaluations == b.evaluations);
      o.seed = 100;
      CHECK(DifferentialEvolution(f, Box(4, -5, 5), o).x != a.x);
    }
  }
}

TEST_CASE("convergence follows std(E) <= atol + tol |mean(E)|", "[de]") {
  // A constant function converges after the first generation: std = 0.
  DeOptions o;
  o.polish = false;
  const FitResult r =
      DifferentialEvolution(Function(2, [](const double*, int) { return 3.0; }), Box(2, 0, 1), o);
  CHECK(r.converged);
  CHECK(r.generations == 1);
  // Population max(5, 15 * 2) = 30: initial 30 and one generation of 30.
  CHECK(r.evaluations == 60);
  // A maxiter of 1 on a hard function stops unconverged.
  o.maxiter = 1;
  o.tol = 1e-12;
  const FitResult s = DifferentialEvolution(Function(2, Rastrigin), Box(2, -5, 5), o);
  CHECK_FALSE(s.converged);
  CHECK(s.generations == 1);
}

TEST_CASE("accepted trials count the trials that replaced their target", "[de]") {
  // Values that only grow with each call: no trial is ever at or below the
  // energy it is compared with, so none is accepted. Values that only fall:
  // every trial is accepted. A constant: every trial ties, and ties are
  // accepted. tol = atol = 0 keeps the moving ones from converging, so each
  // runs maxiter = 7 generations of 30 trials (population 15 * 2).
  for (const DeUpdating updating : {DeUpdating::kImmediate, DeUpdating::kDeferred}) {
    INFO(DeUpdatingName(updating));
    DeOptions o;
    o.polish = false;
    o.updating = updating;
    o.threads = 1;  // one evaluation at a time, so the calls keep their order
    o.tol = 0.0;
    o.maxiter = 7;
    int calls = 0;
    const FitResult rising = DifferentialEvolution(
        Function(2, [&](const double*, int) { return static_cast<double>(++calls); }), Box(2, 0, 1),
        o);
    CHECK(rising.evaluations == 8 * 30);
    CHECK(rising.accepted_trials == 0);
    calls = 0;
    const FitResult falling = DifferentialEvolution(
        Function(2, [&](const double*, int) { return -static_cast<double>(++calls); }), Box(2, 0, 1),
        o);
    CHECK(falling.evaluations == 8 * 30);
    CHECK(falling.accepted_trials == 7 * 30);
    // The constant converges after its first generation (std = 0 <= 0).
    const FitResult constant =
        DifferentialEvolution(Function(2, [](const double*, int) { return 3.0; }), Box(2, 0, 1), o);
    CHECK(constant.generations == 1);
    CHECK(constant.accepted_trials == 30);
  }
}

TEST_CASE("an evaluation budget stops the search", "[de]") {
  DeOptions o = Tight(5);
  o.max_evaluations = 500;
  const FitResult r = DifferentialEvolution(Function(5, Rastrigin), Box(5, -5, 5), o);
  CHECK_FALSE(r.converged);
  CHECK(r.evaluations <= 500 + 75);
}

TEST_CASE("the polish result is kept only when it improves", "[de]") {
  DeOptions o;
  o.seed = 6;
  int calls = 0;
  const FitResult r = DifferentialEvolution(
      Function(2, Rosenbrock), Box(2, -5, 5), o, [&](const std::vector<double>&) {
        ++calls;
        FitResult p;
        p.x = {1.0, 1.0};
        p.value = 0.0;
        p.evaluations = 7;
        return p;
      });
  CHECK(calls == 1);
  CHECK(r.value == 0.0);
  CHECK(r.x == std::vector<double>{1.0, 1.0});
}

TEST_CASE("invalid settings are usage errors", "[de]") {
  DeOptions o;
  o.recombination = 1.5;
  CHECK_THROWS(DifferentialEvolution(Function(2, Rosenbrock), Box(2, -5, 5), o));
  CHECK_THROWS(DifferentialEvolution(Function(2, Rosenbrock), Bounds{{0, 0}, {1, -1}}, DeOptions{}));
}

TEST_CASE("Sobol points are stratified in every dimension", "[de][sobol]") {
  for (int dim : {1, 4, 16}) {
    const int n = 64;
    const auto points = SobolPoints(n, dim);
    for (int d = 0; d < dim; ++d) {
      std::vector<int> seen(n, 0);
      for (int i = 0; i < n; ++i) ++seen[static_cast<size_t>(points[static_cast<size_t>(i * dim + d)] * n)];
      for (int k = 0; k < n; ++k) CHECK(seen[k] == 1);
    }
  }
  // The first points of dimension 2: 0, 1/2, 3/4, 1/4 (Gray-code order), and
  // of dimension 1: 0, 1/2, 1/4, 3/4.
  const auto p = SobolPoints(4, 2);
  CHECK(p[0] == 0.0);
  CHECK(p[2] == 0.5);
  CHECK(p[3] == 0.5);
  CHECK(p[4] + p[6] == 1.0);
}
