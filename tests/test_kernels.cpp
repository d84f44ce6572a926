// The SIMD passes of the objectives (kernels/src/simd) against the scalar
// text of the same definitions (MeanConfidenceLoss, MeanGaussianNll, evaluated
// row by row with the standard library's exp, log1p, tanh), their gradients
// against central differences of that scalar text, and the batch tails: for
// every instruction set this CPU runs and every length from 1 to 2 batches
// plus one, and a long slice.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "calib/metrics.hpp"
#include "calib/objectives/confidence_objectives.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/objectives/variance_objectives.hpp"
#include "calib/rng.hpp"

using namespace calib;

namespace {

ConfidenceSlice RandomConfidences(int n, std::uint64_t seed) {
  Rng rng(seed);
  ConfidenceSlice s;
  s.logit.resize(n);
  s.z.resize(n);
  s.y.resize(n);
  for (int i = 0; i < n; ++i) {
    s.logit(i) = rng.Normal(0.2, 3.0);
    s.z(i) = rng.Normal(0.0, 1.5);
    s.y(i) = rng.Uniform() < 0.4 ? 1.0 : 0.0;
  }
  return s;
}

VarianceSlice RandomVariances(int n, std::uint64_t seed, bool yaw) {
  Rng rng(seed);
  VarianceSlice s;
  s.v.resize(n);
  s.ego_dist.resize(n);
  s.z.resize(n);
  s.residual.resize(n);
  s.yaw = yaw;
  for (int i = 0; i < n; ++i) {
    s.v(i) = yaw ? std::exp(rng.Normal(2.0, 0.5)) : 0.05 * std::exp(rng.Normal(0.0, 0.6));
    s.ego_dist(i) = rng.Uniform(2.0, 60.0);
    s.z(i) = rng.Normal(0.0, 1.2);
    s.residual(i) = rng.Normal(0.0, yaw ? 0.3 : 0.25);
  }
  return s;
}

// A parameter vector inside the default bounds, away from the identity.
template <typename Method>
std::vector<double> Params(Method m, std::uint64_t seed) {
  Rng rng(seed);
  const maps::MethodTraits& t = maps::TraitsOf(m);
  std::vector<double> p;
  for (int j = 0; j < t.num_params; ++j) {
    const auto& q = t.params[static_cast<size_t>(j)];
    // The middle half of a bounded range, scaled down for the wide ones.
    const double lo = std::max(q.lower, -2.0), hi = std::min(q.upper, 3.0);
    p.push_back(lo + (hi - lo) * rng.Uniform(0.25, 0.75));
  }
  return p;
}

// The scalar mean loss of smooth method m (the definitions' text, row by row).
double ScalarMeanLoss(ClsMethod m, const ConfidenceSlice& s, ConfidenceLoss loss, double gamma,
                      const double* p) {
  return maps::VisitMap(m, [&](auto tag) {
    using Map = typename decltype(tag)::type;
    if constexpr (Map::kTraits.kind == maps::FitKind::kSmooth) {
      return MeanConfidenceLoss<Map, double>(s, loss, gamma, p);
    } else {
      return std::nan("");
    }
  });
}

double Relative(double a, double b) { return std::abs(a - b) / std::max(1.0, std::abs(b)); }

}  // namespace

TEST_CASE("kernels: every instruction set's confidence passes equal the scalar definitions",
          "[kernels]") {
  const auto tables = kernels::AvailableKernels();
  REQUIRE(!tables.empty());
  for (const kernels::KernelTable* table : tables) {
    INFO("isa " << table->isa << " (" << table->lanes << " lanes)");
    std::vector<int> lengths;
    for (int n = 1; n <= static_cast<int>(2 * table->lanes + 1); ++n) lengths.push_back(n);
    lengths.push_back(4099);
    for (ClsMethod m : kAllClsMethods) {
      const maps::MethodTraits& t = maps::TraitsOf(m);
      if (t.kind != maps::FitKind::kSmooth) {
        CHECK(table->nll[static_cast<size_t>(m)] == nullptr);
        continue;
      }
      for (ConfidenceLoss loss : {ConfidenceLoss::kNll, ConfidenceLoss::kBrier}) {
        const kernels::ConfidenceSum sum = loss == ConfidenceLoss::kNll
                                               ? table->nll[static_cast<size_t>(m)]
                                               : table->brier[static_cast<size_t>(m)];
        REQUIRE(sum != nullptr);
        for (int n : lengths) {
          INFO(t.name << " " << ConfidenceLossName(loss) << " n=" << n);
          const ConfidenceSlice s = RandomConfidences(n, 100 + static_cast<std::uint64_t>(n));
          const std::vector<double> p = Params(m, 7 + static_cast<std::uint64_t>(n));
          const double gamma = 0.3;
          const kernels::ConfidenceColumns rows{s.logit.data(), s.z.data(), s.y.data(),
                                                static_cast<size_t>(n)};
          double gradient[maps::kMaxParameters] = {};
          const double value = sum(rows, gamma, p.data(), gradient) / n;
          const double value_only = sum(rows, gamma, p.data(), nullptr) / n;
          const double scalar = ScalarMeanLoss(m, s, loss, gamma, p.data());
          CHECK(value == value_only);
          CHECK(Relative(value, scalar) < 1e-13);
          for (int j = 0; j < t.num_params; ++j) {
            std::vector<double> up = p, down = p;
            const double h = 1e-6 * std::max(1.0, std::abs(p[j]));
            up[j] += h;
            down[j] -= h;
            const double numeric = (ScalarMeanLoss(m, s, loss, gamma, up.data()) -
                                    ScalarMeanLoss(m, s, loss, gamma, down.data())) /
                                   (2 * h);
            INFO("d/d" << t.params[static_cast<size_t>(j)].name);
            CHECK(std::abs(gradient[j] / n - numeric) < 1e-6 * std::max(1.0, std::abs(numeric)));
          }
        }
      }
    }
  }
}

TEST_CASE("kernels: a confidence mean unless above a bound has the value's bits or exceeds the bound",
          "[kernels]") {
  for (const kernels::KernelTable* table : kernels::AvailableKernels()) {
    INFO("isa " << table->isa);
    for (ClsMethod m : kAllClsMethods) {
      if (maps::TraitsOf(m).kind != maps::FitKind::kSmooth) {
        CHECK(table->nll_unless_above[static_cast<size_t>(m)] == nullptr);
        continue;
      }
      for (ConfidenceLoss loss : {ConfidenceLoss::kNll, ConfidenceLoss::kBrier}) {
        const bool nll = loss == ConfidenceLoss::kNll;
        const auto sum = nll ? table->nll[static_cast<size_t>(m)] : table->brier[static_cast<size_t>(m)];
        const auto unless = nll ? table->nll_unless_above[static_cast<size_t>(m)]
                                : table->brier_unless_above[static_cast<size_t>(m)];
        REQUIRE(unless != nullptr);
        // Lengths around the checks' spacing (16 batches) and a long slice.
        for (int n : {1, 7, 127, 128, 129, 255, 257, 4099}) {
          INFO(maps::TraitsOf(m).name << " " << ConfidenceLossName(loss) << " n=" << n);
          const ConfidenceSlice s = RandomConfidences(n, 900 + static_cast<std::uint64_t>(n));
          const std::vector<double> p = Params(m, 31 + static_cast<std::uint64_t>(n));
          const kernels::ConfidenceColumns rows{s.logit.data(), s.z.data(), s.y.data(),
                                                static_cast<size_t>(n)};
          const double value = sum(rows, 0.3, p.data(), nullptr) / n;
          const double inf = std::numeric_limits<double>::infinity();
          // At or below the bound: the value, bit for bit.
          CHECK(unless(rows, 0.3, p.data(), inf) == value);
          CHECK(unless(rows, 0.3, p.data(), value) == value);
          CHECK(unless(rows, 0.3, p.data(), 2.0 * value) == value);
          // Above it: a number above the bound, and never above the value
          // (a partial mean of non-negative losses).
          for (double bound : {std::nextafter(value, 0.0), 0.9 * value, 0.1 * value, 0.0}) {
            const double got = unless(rows, 0.3, p.data(), bound);
            CHECK(got > bound);
            CHECK(got <= value);
          }
          // A bound the first rows pass stops the pass there: a mean of part
          // of the rows, below the whole mean (every loss here is positive).
          if (n == 4099) CHECK(unless(rows, 0.3, p.data(), 0.0) < value);
        }
      }
    }
  }
}

TEST_CASE("kernels: every instruction set's variance passes equal the scalar definitions",
          "[kernels]") {
  for (const kernels::KernelTable* table : kernels::AvailableKernels()) {
    INFO("isa " << table->isa);
    for (RegMethod m : kAllRegMethods) {
      const maps::MethodTraits& t = maps::TraitsOf(m);
      for (bool yaw : {false, true}) {
        for (int n : {1, 3, static_cast<int>(table->lanes), static_cast<int>(table->lanes) + 1,
                      2500}) {
          INFO(t.name << " yaw=" << yaw << " n=" << n);
          VarianceSlice s = RandomVariances(n, 300 + static_cast<std::uint64_t>(n), yaw);
          std::vector<double> p = Params(m, 11 + static_cast<std::uint64_t>(n));
          if (m == RegMethod::kDepth) {
            // a d + b: positive everywhere without the floor; with yaw, a law
            // that the floor holds at d > 30 (rows kept away from the kink,
            // where a difference quotient straddles it): the floor's flat
            // derivative is covered too.
            p = yaw ? std::vector<double>{-0.002, 0.06} : std::vector<double>{0.001, 0.02};
            for (Eigen::Index i = 0; i < s.size(); ++i)
              if (std::abs(s.ego_dist(i) - 30.0) < 5.0) s.ego_dist(i) = 10.0;
          }
          const double gamma = 0.3;
          const kernels::VarianceColumns rows{s.v.data(), s.ego_dist.data(), s.z.data(),
                                              s.residual.data(), static_cast<size_t>(n), yaw};
          double gradient[maps::kMaxParameters] = {};
          const double value =
              table->gaussian_nll[static_cast<size_t>(m)](rows, gamma, p.data(), gradient) / n;
          const double scalar = maps::VisitMap(m, [&](auto tag) {
            return MeanGaussianNll<typename decltype(tag)::type, double>(s, gamma, p.data());
          });
          CHECK(Relative(value, scalar) < 1e-13);
          for (int j = 0; j < t.num_params; ++j) {
            std::vector<double> up = p, down = p;
            const double h = 1e-7 * std::max(1e-3, std::abs(p[j]));
            up[j] += h;
            down[j] -= h;
            const double numeric = maps::VisitMap(m, [&](auto tag) {
              using Map = typename decltype(tag)::type;
              return (MeanGaussianNll<Map, double>(s, gamma, up.data()) -
                      MeanGaussianNll<Map, double>(s, gamma, down.data())) /
                     (2 * h);
            });
            INFO("d/d" << t.params[static_cast<size_t>(j)].name);
            CHECK(std::abs(gradient[j] / n - numeric) < 1e-5 * std::max(1.0, std::abs(numeric)));
          }
          // Standardised residuals of a block in the middle: every row.
          const size_t begin = static_cast<size_t>(n) / 3, end = static_cast<size_t>(n);
          std::vector<double> out(end - begin, -1.0);
          table->standardised_residuals[static_cast<size_t>(m)](rows, begin, end, gamma, p.data(),
                                                                out.data());
          for (size_t i = begin; i < end; ++i) {
            const double w = maps::VisitMap(m, [&](auto tag) {
              return FlooredOutput<typename decltype(tag)::type, double>(
                  p.data(), s.v(i), s.ego_dist(i), s.z(i), gamma);
            });
            const double expected =
                yaw ? std::abs(s.residual(i)) * std::sqrt(w) : std::abs(s.residual(i)) / std::sqrt(w);
            CHECK(Relative(out[i - begin], expected) < 1e-14);
          }
          // The same residuals with their coverage cells (the MCA objective's
          // pass), the tail included, and the cells of non-finite residuals.
          std::vector<double> with_cells(end - begin, -1.0);
          std::vector<std::int64_t> cells(end - begin, -1);
          const auto cells_of = table->standardised_residual_cells[static_cast<size_t>(m)];
          cells_of(rows, begin, end, gamma, p.data(), with_cells.data(),
                   CoverageLevels::kCellsPerUnit, CoverageLevels::kCells, cells.data());
          for (size_t i = 0; i < end - begin; ++i) {
            INFO("row " << begin + i << ": " << with_cells[i]);
            CHECK(std::memcmp(&with_cells[i], &out[i], sizeof(double)) == 0);
            CHECK(cells[i] == CoverageCell(with_cells[i]));
          }
          if (n < 3) continue;
          VarianceSlice odd = s;
          odd.residual(0) = NAN;
          odd.residual(1) = INFINITY;
          odd.residual(2) = 1e200;
          const kernels::VarianceColumns odd_rows{odd.v.data(), odd.ego_dist.data(), odd.z.data(),
                                                  odd.residual.data(), 3, yaw};
          double odd_out[3];
          std::int64_t odd_cells[3];
          cells_of(odd_rows, 0, 3, gamma, p.data(), odd_out, CoverageLevels::kCellsPerUnit,
                   CoverageLevels::kCells, odd_cells);
          CHECK(odd_cells[0] == CoverageLevels::kCells + 1);
          CHECK(odd_cells[1] == CoverageLevels::kCells);
          CHECK(odd_cells[2] == CoverageLevels::kCells);
        }
      }
    }
  }
}

// Bits of x as an integer whose difference counts the doubles between two
// values of one sign.
static std::int64_t Ordered(double x) {
  std::int64_t i;
  std::memcpy(&i, &x, sizeof i);
  return i;
}

TEST_CASE("kernels: every instruction set's application passes equal the scalar maps, row by "
          "row and wherever a row sits in its batch", "[kernels]") {
  for (const kernels::KernelTable* table : kernels::AvailableKernels()) {
    INFO("isa " << table->isa);
    const size_t lanes = table->lanes;
    std::vector<int> lengths;
    for (int n = 1; n <= static_cast<int>(2 * lanes + 1); ++n) lengths.push_back(n);
    lengths.push_back(4099);
    // Confidences: logits out to +-40 (sigmoid at its ends) and exactly 0.
    for (ClsMethod m : kAllClsMethods) {
      const maps::MethodTraits& t = maps::TraitsOf(m);
      const auto pass = table->calibrated_confidence[static_cast<size_t>(m)];
      if (t.kind != maps::FitKind::kSmooth) {
        CHECK(pass == nullptr);
        continue;
      }
      REQUIRE(pass != nullptr);
      std::int64_t worst_ulps = 0;
      for (int n : lengths) {
        INFO(t.name << " n=" << n);
        ConfidenceSlice s = RandomConfidences(n + static_cast<int>(lanes), 500 + static_cast<std::uint64_t>(n));
        s.logit(0) = 40.0;
        if (n > 1) s.logit(1) = -40.0;
        if (n > 2) s.logit(2) = 0.0;
        const std::vector<double> p = Params(m, 9 + static_cast<std::uint64_t>(n));
        const double gamma = 0.3;
        std::vector<double> out(static_cast<size_t>(n), -1.0);
        pass(s.logit.data(), s.z.data(), static_cast<size_t>(n), gamma, p.data(), out.data());
        for (int i = 0; i < n; ++i) {
          const double scalar = maps::CalibratedConfidence(m, p.data(), {}, s.logit(i), s.z(i), gamma);
          INFO("row " << i << " logit " << s.logit(i) << ": " << out[static_cast<size_t>(i)] << " vs " << scalar);
          CHECK(std::abs(out[static_cast<size_t>(i)] - scalar) <= 1e-14 * scalar);
          worst_ulps = std::max(worst_ulps, std::abs(Ordered(out[static_cast<size_t>(i)]) - Ordered(scalar)));
        }
        // The same rows one to lanes - 1 places later in their batches: the same bits.
        for (size_t shift = 1; shift < lanes; ++shift) {
          // Rows n .. n + shift - 1 of the slice first, then rows 0 .. n - 1.
          std::vector<double> l, z;
          for (size_t k = 0; k < shift; ++k) {
            l.push_back(s.logit(n + static_cast<int>(k)));
            z.push_back(s.z(n + static_cast<int>(k)));
          }
          l.insert(l.end(), s.logit.data(), s.logit.data() + n);
          z.insert(z.end(), s.z.data(), s.z.data() + n);
          std::vector<double> shifted(l.size(), -1.0);
          pass(l.data(), z.data(), l.size(), gamma, p.data(), shifted.data());
          for (int i = 0; i < n; ++i)
            CHECK(std::memcmp(&shifted[shift + static_cast<size_t>(i)], &out[static_cast<size_t>(i)],
                              sizeof(double)) == 0);
        }
      }
      INFO(t.name << ": at most " << worst_ulps << " doubles from the scalar map");
      CHECK(worst_ulps <= 64);
    }
    // Variances: every map and output kind, the floor reached by Depth.
    for (RegMethod m : kAllRegMethods) {
      const maps::MethodTraits& t = maps::TraitsOf(m);
      const auto pass = table->calibrated_variance[static_cast<size_t>(m)];
      REQUIRE(pass != nullptr);
      for (int n : lengths) {
        INFO(t.name << " n=" << n);
        const VarianceSlice s = RandomVariances(n, 700 + static_cast<std::uint64_t>(n), n % 2 == 1);
        std::vector<double> p = Params(m, 13 + static_cast<std::uint64_t>(n));
        if (m == RegMethod::kDepth) p = {-0.002, 0.06};  // floored beyond d = 30
        const double gamma = 0.3;
        std::vector<double> out(static_cast<size_t>(n), -1.0);
        pass(s.v.data(), s.ego_dist.data(), s.z.data(), static_cast<size_t>(n), gamma, p.data(), out.data());
        for (int i = 0; i < n; ++i) {
          const double scalar =
              maps::CalibratedVariance(m, p.data(), s.v(i), s.ego_dist(i), s.z(i), gamma);
          INFO("row " << i << ": " << out[static_cast<size_t>(i)] << " vs " << scalar);
          CHECK(std::abs(out[static_cast<size_t>(i)] - scalar) <= 1e-14 * scalar);
          // TS and Depth use no transcendental function: the same bits.
          if (m != RegMethod::kDATS) CHECK(out[static_cast<size_t>(i)] == scalar);
        }
      }
    }
  }
}

TEST_CASE("kernels: CALIB_SIMD names an instruction set; the default is the widest",
          "[kernels]") {
  const auto tables = kernels::AvailableKernels();
  const char* forced = std::getenv("CALIB_SIMD");
  if (forced == nullptr) CHECK(kernels::ActiveKernels().isa == tables.front()->isa);
  for (size_t i = 1; i < tables.size(); ++i) CHECK(tables[i - 1]->lanes >= tables[i]->lanes);
  CHECK(tables.back()->lanes >= 1);
}

TEST_CASE("kernels: a row's standardised residual has the same bits whatever rows share its "
          "batch (the MCA objective reorders its rows)", "[kernels]") {
  // DA-TS with s_sigma 1: z ~ N(0, 1.2) puts tanh's argument on both sides of
  // 0.625, so the slice's own batches mix xsimd's two branches, while in
  // order of |z| almost every batch takes one.
  const int n = 4000;
  const VarianceSlice s = RandomVariances(n, 77, false);
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](Eigen::Index a, Eigen::Index b) { return std::abs(s.z(a)) < std::abs(s.z(b)); });
  VarianceSlice sorted;
  sorted.v = s.v(order);
  sorted.ego_dist = s.ego_dist(order);
  sorted.z = s.z(order);
  sorted.residual = s.residual(order);
  const double p[3] = {1.1, 0.02, 1.0};
  for (const kernels::KernelTable* table : kernels::AvailableKernels()) {
    INFO("isa " << table->isa);
    const auto pass = table->standardised_residual_cells[static_cast<size_t>(RegMethod::kDATS)];
    auto run = [&](const VarianceSlice& slice, std::vector<double>* out, std::vector<std::int64_t>* cells) {
      const kernels::VarianceColumns rows{slice.v.data(), slice.ego_dist.data(), slice.z.data(),
                                          slice.residual.data(), static_cast<size_t>(n), false};
      out->assign(static_cast<size_t>(n), 0.0);
      cells->assign(static_cast<size_t>(n), 0);
      pass(rows, 0, static_cast<size_t>(n), 0.3, p, out->data(), CoverageLevels::kCellsPerUnit,
           CoverageLevels::kCells, cells->data());
    };
    std::vector<double> own, reordered;
    std::vector<std::int64_t> own_cells, reordered_cells;
    run(s, &own, &own_cells);
    run(sorted, &reordered, &reordered_cells);
    int differ = 0;
    for (int k = 0; k < n; ++k) {
      const size_t i = static_cast<size_t>(order[static_cast<size_t>(k)]);
      differ += std::memcmp(&own[i], &reordered[static_cast<size_t>(k)], sizeof(double)) != 0 ||
                own_cells[i] != reordered_cells[static_cast<size_t>(k)];
    }
    CHECK(differ == 0);
  }
}

namespace {

// Rows whose double-pass residual sits on a level's half-width or a cell's
// edge (or one or two doubles beside it): the rows a float pass is most
// likely to misplace. Every third row is left as drawn.
VarianceSlice NearBoundaries(const kernels::KernelTable& table, RegMethod m, VarianceSlice s,
                             double gamma, const double* p, std::uint64_t seed) {
  const kernels::VarianceColumns rows{s.v.data(), s.ego_dist.data(), s.z.data(),
                                      s.residual.data(), static_cast<size_t>(s.size()), s.yaw};
  std::vector<double> standardised(static_cast<size_t>(s.size()));
  table.standardised_residuals[static_cast<size_t>(m)](rows, 0, standardised.size(), gamma, p,
                                                       standardised.data());
  const CoverageLevels& levels = LevelsOf(McaVariant::kDesign);
  Rng rng(seed);
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    const double now = standardised[static_cast<size_t>(i)];
    if (i % 3 == 0 || !(now > 0.0)) continue;
    double target;
    if (i % 3 == 1) {
      const auto k = static_cast<size_t>(1 + rng.Uniform() * 98);  // finite half-widths
      target = levels.half_widths[k];
    } else {
      target = std::floor(rng.Uniform(1.0, 4.0 * CoverageLevels::kCellsPerUnit)) /
               CoverageLevels::kCellsPerUnit;
    }
    // The residual scales the standardised one (|r| sqrt(w) for yaw too).
    s.residual(i) *= target / now;
    const int nudge = static_cast<int>(i % 5) - 2;
    for (int k = 0; k < std::abs(nudge); ++k)
      s.residual(i) = std::nextafter(s.residual(i), nudge > 0 ? INFINITY : -INFINITY);
  }
  return s;
}

}  // namespace

TEST_CASE("kernels: the float32 MCA pass's intervals hold the double pass's residual, for every "
          "instruction set (its error is within a quarter of its margin)", "[kernels][mca]") {
  const double u = 0x1p-24;
  for (const kernels::KernelTable* table : kernels::AvailableKernels()) {
    INFO("isa " << table->isa);
    CHECK(table->standardised_cell_pairs_f32[static_cast<size_t>(RegMethod::kDepth)] == nullptr);
    for (RegMethod m : {RegMethod::kTS, RegMethod::kDATS}) {
      const auto float_pass = table->standardised_cell_pairs_f32[static_cast<size_t>(m)];
      REQUIRE(float_pass != nullptr);
      for (bool yaw : {false, true}) {
        for (double gamma : {0.0, 0.3, 0.5, 0.9, 0.95}) {
          for (int n : {1, 3, 2 * static_cast<int>(table->lanes) + 1, 6000}) {
            // Parameters in the middle of the fit bounds, at their ends, and
            // at the ends of the range the float pass takes.
            std::vector<std::vector<double>> params = {Params(m, 5 + static_cast<size_t>(n))};
            if (m == RegMethod::kTS) {
              params.insert(params.end(), {{0.01}, {100.0}, {1e-6}, {1e6}});
            } else {
              params.insert(params.end(), {{0.01, 0.0, 10.0},
                                           {100.0, 0.5, -10.0},
                                           {1e-6, 0.0, 1e6},
                                           {1e6, 1e15, -1e6},
                                           {1e-6, 1e-40, 1e-40}});
            }
            for (const auto& p : params) {
              INFO(maps::TraitsOf(m).name << " yaw=" << yaw << " gamma=" << gamma << " n=" << n
                                          << " p0=" << p[0]);
              REQUIRE(McaFloatPassTakesParams(m, p.data(), gamma));
              const VarianceSlice s = NearBoundaries(
                  *table, m, RandomVariances(n, 900 + static_cast<size_t>(n), yaw), gamma, p.data(),
                  17);
              CHECK(McaFloatPassTakesRows(m, s));
              const size_t rows_n = static_cast<size_t>(n);
              const kernels::VarianceColumns rows{s.v.data(), s.ego_dist.data(), s.z.data(),
                                                  s.residual.data(), rows_n, yaw};
              std::vector<double> exact(rows_n);
              table->standardised_residuals[static_cast<size_t>(m)](rows, 0, rows_n, gamma,
                                                                    p.data(), exact.data());
              const Eigen::VectorXf v = s.v.cast<float>().matrix(), z = s.z.cast<float>().matrix(),
                                    r = s.residual.cast<float>().matrix();
              const kernels::VarianceColumnsF32 rows32{v.data(), z.data(), r.data(), rows_n, yaw};
              const float margin = McaFloatPassMargin(m, gamma);
              // A margin far below a cell's width (so that intervals span at
              // most two cells) up to gamma 0.9, and above the float error it
              // must cover. Beyond 0.9 it is wider (1 / (1 - gamma)): more rows
              // span three cells and are settled in double, still correctly.
              if (gamma <= 0.9) CHECK(margin * 4.0 < 1.0 / CoverageLevels::kCellsPerUnit);
              CHECK(margin > 8 * u);
              std::vector<std::int32_t> pairs(rows_n, -1);
              std::vector<float> approximate(rows_n);
              float_pass(rows32, 0, rows_n, gamma, p.data(), margin,
                         static_cast<float>(CoverageLevels::kCellsPerUnit),
                         static_cast<std::int32_t>(CoverageLevels::kCells), pairs.data(),
                         approximate.data());
              const std::int32_t undecided = 2 * (static_cast<std::int32_t>(CoverageLevels::kCells) + 1);
              double worst = 0.0;
              int wrong = 0, unsettled = 0;
              for (size_t i = 0; i < rows_n; ++i) {
                worst = std::max(worst, std::abs(approximate[i] - exact[i]) /
                                            std::max(exact[i], 1e-30));
                if (pairs[i] == undecided) {
                  ++unsettled;
                  continue;
                }
                const std::int64_t lo = pairs[i] / 2, hi = lo + pairs[i] % 2;
                const std::int64_t cell = CoverageCell(exact[i]);
                wrong += cell < lo || cell > hi;
              }
              INFO("largest relative error " << worst / u << " u; margin " << margin / u
                                             << " u; undecided " << unsettled);
              CHECK(wrong == 0);
              CHECK(worst <= margin / 4.0);
            }
          }
        }
      }
    }
    // A NaN residual is undecided; +inf is the last cell with its neighbour.
    const float v[3] = {1.0f, 1.0f, 1.0f}, z[3] = {0.0f, 0.0f, 0.0f};
    const float r[3] = {NAN, INFINITY, 0.0f};
    const kernels::VarianceColumnsF32 odd{v, z, r, 3, false};
    const double p = 1.0;
    std::int32_t pairs[3];
    table->standardised_cell_pairs_f32[static_cast<size_t>(RegMethod::kTS)](
        odd, 0, 3, 0.3, &p, McaFloatPassMargin(RegMethod::kTS, 0.3),
        static_cast<float>(CoverageLevels::kCellsPerUnit),
        static_cast<std::int32_t>(CoverageLevels::kCells), pairs, nullptr);
    CHECK(pairs[0] == 2 * (CoverageLevels::kCells + 1));
    CHECK(pairs[1] == 2 * CoverageLevels::kCells);
    CHECK(pairs[2] == 0);
  }
}
