// The O(N) coverage curve against the direct definition of DESIGN section 5,
// and MCA on residuals whose curve is known in closed form.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "calib/math.hpp"
#include "calib/metrics.hpp"
#include "calib/rng.hpp"

using namespace calib;

namespace {

// Direct definition: one pass over the residuals per nominal level.
std::vector<double> DirectCoverage(const std::vector<double>& r, const std::vector<double>& p) {
  std::vector<double> c;
  for (double level : p) {
    const double half = level >= 1.0 ? INFINITY : math::NormalQuantile(0.5 + level / 2.0);
    double count = 0;
    for (double v : r) count += std::abs(v) <= half ? 1 : 0;
    c.push_back(count / r.size());
  }
  return c;
}

}  // namespace

TEST_CASE("O(N) coverage equals the per-level definition", "[mca]") {
  Rng rng(7);
  for (McaVariant variant : {McaVariant::kDesign, McaVariant::kUncertaintyToolbox}) {
    for (double scale : {0.3, 1.0, 2.5}) {
      std::vector<double> r;
      for (int i = 0; i < 3000; ++i) r.push_back(scale * rng.Normal());
      r.push_back(0.0);  // exactly zero: counted from level 0 on
      // Residuals exactly on interval edges.
      const auto& levels = LevelsOf(variant);
      r.push_back(levels.half_widths[37]);
      r.push_back(-levels.half_widths[80]);
      const CoverageCurve fast = ComputeCoverage(r, variant);
      const auto direct = DirectCoverage(r, levels.levels);
      REQUIRE(fast.coverage.size() == direct.size());
      for (size_t k = 0; k < direct.size(); ++k) {
        CHECK(std::abs(fast.coverage[k] - direct[k]) <= 1e-12);
      }
    }
  }
}

TEST_CASE("MCA of a single residual has a closed form", "[mca]") {
  // r = 1: covered from the first level p >= 2 Phi(1) - 1 = 0.6827 on, i.e.
  // k >= 69. Trapezoid over |c_k - p_k| with c = 0 below and 1 from k = 69.
  const std::vector<double> r = {1.0};
  const CoverageCurve c = ComputeCoverage(r, McaVariant::kDesign);
  for (int k = 0; k <= 100; ++k) CHECK(c.coverage[k] == (k >= 69 ? 1.0 : 0.0));
  double expected = 0;
  for (int k = 0; k < 100; ++k) {
    auto d = [](int j) { return std::abs((j >= 69 ? 1.0 : 0.0) - j / 100.0); };
    expected += 0.005 * (d(k) + d(k + 1));
  }
  CHECK(MiscalibrationArea(c, McaVariant::kDesign) == Approx(expected).epsilon(1e-12));
}

TEST_CASE("MCA of a calibrated Gaussian sample is near zero and grows with mis-scaling",
          "[mca]") {
  Rng rng(11);
  std::vector<double> z;
  for (int i = 0; i < 20000; ++i) z.push_back(rng.Normal());
  auto mca_at = [&](double scale) {
    std::vector<double> r;
    for (double v : z) r.push_back(v * scale);
    return MiscalibrationArea(ComputeCoverage(r, McaVariant::kDesign), McaVariant::kDesign);
  };
  // The sampling error of the coverage is at most 0.5 / sqrt(n) = 0.0035.
  CHECK(mca_at(1.0) < 0.01);
  CHECK(mca_at(1.5) > mca_at(1.2));
  CHECK(mca_at(1.2) > mca_at(1.0));
  CHECK(mca_at(0.5) > mca_at(0.8));
  CHECK(mca_at(0.8) > mca_at(1.0));
}

TEST_CASE("toolbox area splits a crossing of the diagonal", "[mca]") {
  // A curve 0.1 above the diagonal then 0.1 below over one segment of width
  // h = 0.5: two triangles of base h / 2 and height 0.1 (0.0125 each); the
  // trapezoid rule instead takes h * (0.1 + 0.1) / 2.
  CoverageCurve c;
  c.levels = {0.0, 0.5};
  c.coverage = {0.1, 0.4};
  CHECK(MiscalibrationArea(c, McaVariant::kUncertaintyToolbox) == Approx(0.025));
  CHECK(MiscalibrationArea(c, McaVariant::kDesign) == Approx(0.05));
}

TEST_CASE("the level bucket of every residual on and beside each edge is the first level "
          "holding it", "[mca]") {
  for (McaVariant variant : {McaVariant::kDesign, McaVariant::kUncertaintyToolbox}) {
    const CoverageLevels& levels = LevelsOf(variant);
    // The narrowest level interval (near 0: about 0.0125 for 1 / 100 levels)
    // is wider than a table cell (1 / 512): one step settles every bucket.
    CHECK(levels.max_steps == 1);
    const auto& q = levels.half_widths;
    std::vector<double> probes = {0.0, 5.0, 1e300, INFINITY};
    for (size_t k = 0; k + 1 < q.size(); ++k)
      for (double v : {q[k], std::nextafter(q[k], 0.0), std::nextafter(q[k], INFINITY)})
        probes.push_back(v);
    for (int j = 0; j <= CoverageLevels::kBucketTable + 1; ++j) {
      const double a = j * CoverageLevels::kBucketStep;
      for (double v : {a, std::nextafter(a, 0.0), std::nextafter(a, INFINITY)}) probes.push_back(v);
    }
    for (double v : probes) {
      if (v < 0) continue;
      size_t first = 0;  // the per-level definition: the first k with v <= q_k
      while (!(v <= q[first])) ++first;
      INFO("|r| = " << v);
      CHECK(CoverageBucket(v, levels) == static_cast<int>(first));
    }
  }
}

TEST_CASE("the fine coverage cell of a residual gives the first level holding it, on and "
          "beside every edge of a level and of a cell", "[mca]") {
  for (McaVariant variant : {McaVariant::kDesign, McaVariant::kUncertaintyToolbox}) {
    const CoverageLevels& levels = LevelsOf(variant);
    const auto& q = levels.half_widths;
    REQUIRE(levels.cell_bucket.size() == static_cast<size_t>(CoverageLevels::kCells + 2));
    std::vector<double> probes = {0.0, -0.0, 3.9999999, 4.0, 5.0, 1e300, INFINITY, NAN, -1.0,
                                  -INFINITY, 1e-310, std::numeric_limits<double>::denorm_min()};
    for (size_t k = 0; k + 1 < q.size(); ++k)
      for (double v : {q[k], std::nextafter(q[k], 0.0), std::nextafter(q[k], INFINITY)})
        probes.push_back(v);
    for (std::int64_t c = 0; c <= CoverageLevels::kCells + 1; ++c) {
      const double a = static_cast<double>(c) / CoverageLevels::kCellsPerUnit;
      for (double v : {a, std::nextafter(a, 0.0), std::nextafter(a, INFINITY)}) probes.push_back(v);
    }
    int mixed = 0;
    for (std::uint8_t b : levels.cell_bucket) mixed += b == CoverageLevels::kMixedCell;
    // A boundary in each of at most levels - 1 cells, and the NaN cell.
    CHECK(mixed >= 1);
    CHECK(mixed <= static_cast<int>(q.size()));
    for (double v : probes) {
      const std::int64_t cell = CoverageCell(v);
      INFO("|r| = " << v << ", cell " << cell);
      REQUIRE(cell >= 0);
      REQUIRE(cell <= CoverageLevels::kCells + 1);
      if (std::isnan(v) || v < 0) {
        CHECK(cell == CoverageLevels::kCells + 1);
        // CoverageBucket's domain is |r| >= 0 or NaN.
        if (std::isnan(v)) CHECK(CoverageBucketInCell(v, cell, levels) == CoverageBucket(v, levels));
        continue;
      }
      // The cell is [c / kCellsPerUnit, (c + 1) / kCellsPerUnit) exactly, [4, inf] past them.
      if (cell < CoverageLevels::kCells) {
        CHECK(static_cast<double>(cell) / CoverageLevels::kCellsPerUnit <= v);
        CHECK(v < static_cast<double>(cell + 1) / CoverageLevels::kCellsPerUnit);
      } else {
        CHECK(v >= 4.0);
      }
      size_t first = 0;  // the per-level definition: the first k with v <= q_k
      while (!(v <= q[first])) ++first;
      CHECK(CoverageBucketInCell(v, cell, levels) == static_cast<int>(first));
    }
  }
}
