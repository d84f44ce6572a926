// The bootstrap's cost model (calib/bootstrap_cost.hpp), as the sweep's
// order and time estimate use it: nothing without --bootstrap; a fixed part
// (the per-frame statistics) and a part a resample, both in proportion to
// the rows; the detector's statistics built once for every threshold, an
// artefact's once a threshold; and the order of the measured costs
// (libcalib/src/bootstrap_cost.cpp: regression above classification).
#include <catch2/catch.hpp>

#include "calib/bootstrap_cost.hpp"

using namespace calib;

namespace {

const std::optional<Task> kDetector = std::nullopt;
const std::optional<Task> kCls = Task::kClassification;
const std::optional<Task> kReg = Task::kRegression;

}  // namespace

TEST_CASE("the bootstrap costs nothing without resamples or rows", "[schedule][bootstrap]") {
  for (const auto& task : {kDetector, kCls, kReg}) {
    CHECK(ExpectedBootstrapSeconds(20000, 12, 0, task) == 0.0);
    CHECK(ExpectedBootstrapSeconds(0, 12, 200, task) == 0.0);
    CHECK(ExpectedBootstrapSeconds(20000, 12, 200, task) > 0.0);
  }
}

TEST_CASE("the bootstrap's cost: statistics once, then each resample", "[schedule][bootstrap]") {
  for (const auto& task : {kDetector, kCls, kReg}) {
    const double r100 = ExpectedBootstrapSeconds(20000, 12, 100, task);
    const double r200 = ExpectedBootstrapSeconds(20000, 12, 200, task);
    const double r300 = ExpectedBootstrapSeconds(20000, 12, 300, task);
    // Each resample adds the same; the statistics come before the first.
    CHECK(r300 - r200 == Approx(r200 - r100).epsilon(1e-12));
    CHECK(r100 > r200 - r100);
    // In proportion to the rows.
    CHECK(ExpectedBootstrapSeconds(40000, 12, 200, task) == Approx(2.0 * r200).epsilon(1e-12));
  }
  // The detector's one set of statistics serves every threshold; an
  // artefact's statistics and sums are made threshold by threshold.
  CHECK(ExpectedBootstrapSeconds(20000, 1, 200, kDetector) == ExpectedBootstrapSeconds(20000, 12, 200, kDetector));
  for (const auto& task : {kCls, kReg})
    CHECK(ExpectedBootstrapSeconds(20000, 12, 200, task) ==
          Approx(12.0 * ExpectedBootstrapSeconds(20000, 1, 200, task)).epsilon(1e-12));
  // As measured: a regression artefact's resamples cost more than a
  // classification one's (coverage of 7 outputs and KS against 5 sums).
  CHECK(ExpectedBootstrapSeconds(20000, 12, 200, kReg) > ExpectedBootstrapSeconds(20000, 12, 200, kCls));
}
