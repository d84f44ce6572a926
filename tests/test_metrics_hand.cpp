// Metrics on cases small enough to work out by hand (DESIGN section 5).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "calib/math.hpp"
#include "calib/metrics.hpp"

using calib::ClassificationOptions;
using calib::ComputeClassificationMetrics;

TEST_CASE("four detections in four bins", "[metrics][hand]") {
  // Bins of width 0.04: 0.1 -> 2, 0.3 -> 7, 0.35 -> 8, 0.9 -> 22.
  const std::vector<double> s = {0.1, 0.3, 0.35, 0.9};
  const std::vector<std::uint8_t> y = {0, 1, 0, 1};
  const std::vector<double> d = {NAN, 0.5, NAN, 1.0};
  const auto m = ComputeClassificationMetrics(s, y, d, ClassificationOptions{});
  // D-ECE = (0.1 + 0.7 + 0.35 + 0.1) / 4.
  CHECK(m.dece == Approx(0.3125).epsilon(1e-12));
  // lq = 0, 0.75, 0, 0.5: (0.1 + 0.45 + 0.35 + 0.4) / 4.
  CHECK(m.laece == Approx(0.325).epsilon(1e-12));
  CHECK(m.laace == Approx(0.325).epsilon(1e-12));
  CHECK(m.nll == Approx(-(std::log(0.9) + std::log(0.3) + std::log(0.65) + std::log(0.9)) / 4)
                     .epsilon(1e-12));
  CHECK(m.brier == Approx((0.01 + 0.49 + 0.1225 + 0.01) / 4).epsilon(1e-12));
  CHECK(m.reliability.count[2] == 1);
  CHECK(m.reliability.count[7] == 1);
  CHECK(m.reliability.count[8] == 1);
  CHECK(m.reliability.count[22] == 1);
  CHECK(std::isnan(m.reliability.mean_confidence[0]));
  CHECK(m.reliability.mean_lq[7] == Approx(0.75));
}

TEST_CASE("two detections sharing a bin are averaged before the gap", "[metrics][hand]") {
  // 0.41 and 0.43 fall in bin 10, 0.5 in bin 12.
  const std::vector<double> s = {0.41, 0.43, 0.5};
  const std::vector<std::uint8_t> y = {1, 0, 1};
  const std::vector<double> d = {0.0, NAN, 2.0};
  const auto m = ComputeClassificationMetrics(s, y, d, ClassificationOptions{});
  // bin 10: |0.42 - 0.5| * 2/3; bin 12: |0.5 - 1| * 1/3.
  CHECK(m.dece == Approx(0.08 * 2 / 3 + 0.5 / 3).epsilon(1e-12));
  // lq = 1, 0, 0 (d = tau gives 0): bin 10 mean lq 0.5, bin 12 lq 0.
  CHECK(m.laece == Approx(0.08 * 2 / 3 + 0.5 / 3).epsilon(1e-12));
  // LaACE: (|0.41 - 1| + 0.43 + 0.5) / 3.
  CHECK(m.laace == Approx((0.59 + 0.43 + 0.5) / 3).epsilon(1e-12));
}

TEST_CASE("confidences exactly 0 and 1 land in the end bins and are clipped", "[metrics][hand]") {
  const std::vector<double> s = {0.0, 1.0};
  const std::vector<std::uint8_t> y = {1, 0};
  const std::vector<double> d = {0.0, NAN};
  const auto m = ComputeClassificationMetrics(s, y, d, ClassificationOptions{});
  CHECK(m.reliability.count.front() == 1);
  CHECK(m.reliability.count.back() == 1);
  CHECK(m.dece == Approx(1.0));
  // Both are confident mistakes, clipped to 1e-6 and 1 - 1e-6.
  CHECK(m.nll == Approx(-(std::log(1e-6) + std::log(1.0 - (1.0 - 1e-6))) / 2).epsilon(1e-12));
  CHECK(m.brier == Approx((1 - 1e-6) * (1 - 1e-6)).epsilon(1e-12));
}

TEST_CASE("localisation quality", "[metrics][hand]") {
  CHECK(calib::LocalisationQuality(true, 0.5, 2.0) == Approx(0.75));
  CHECK(calib::LocalisationQuality(true, 3.0, 2.0) == 0.0);
  CHECK(calib::LocalisationQuality(false, 0.1, 2.0) == 0.0);
}

TEST_CASE("KS of one point against chi-square(3)", "[metrics][hand]") {
  // One sample at x: D = max(1 - F(x), F(x)). chi2(3) CDF at 3 is 0.6083748237.
  const std::vector<double> m2 = {3.0};
  CHECK(calib::KsChiSquare(m2, 3.0) == Approx(0.608374823728911).epsilon(1e-10));
}

TEST_CASE("KS of long samples equals its definition over std::sort's order", "[metrics]") {
  // KsChiSquare radix-sorts long samples of non-negative values; the
  // definition, D = max_i max((i + 1) / n - F(x_i), F(x_i) - i / n) over the
  // sorted sample, is evaluated here over std::sort's order. Duplicates,
  // zeros, subnormals, +inf, and (falling back to std::sort) a negative
  // value and a NaN-free sample with -0.
  auto definition = [](std::vector<double> x) {
    std::sort(x.begin(), x.end());
    const double n = static_cast<double>(x.size());
    double d = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      const double f = calib::math::ChiSquareCdf(x[i], 3.0);
      d = std::max({d, static_cast<double>(i + 1) / n - f, f - static_cast<double>(i) / n});
    }
    return d;
  };
  std::uint64_t state = 12345;
  auto next = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1p-53;
  };
  for (size_t n : {1023, 16383, 16384, 50000}) {
    for (int variant = 0; variant < 3; ++variant) {
      std::vector<double> x(n);
      for (size_t i = 0; i < n; ++i) x[i] = -2.0 * std::log(1.0 - next()) * 1.5;  // chi-square-like
      for (size_t i = 0; i < n; i += 7) x[i] = x[(i * 31) % n];                    // duplicates
      x[1] = 0.0;
      x[2] = 4.9e-324;
      x[3] = INFINITY;
      if (variant == 1) x[5] = -0.5;
      if (variant == 2) x[6] = -0.0;
      INFO("n " << n << " variant " << variant);
      CHECK(calib::KsChiSquare(x, 3.0) == definition(x));
    }
  }
}

TEST_CASE("standardised residuals wrap yaw and use kappa", "[metrics][hand]") {
  using calib::StandardisedResidual;
  CHECK(StandardisedResidual(3.0, 1.0, 4.0, false) == Approx(1.0));
  // gt 3.1, mu -3.1: raw 6.2 wraps to 6.2 - 2 pi; kappa 100 -> sigma 0.1.
  CHECK(StandardisedResidual(3.1, -3.1, 100.0, true) ==
        Approx((6.2 - 2 * calib::math::kPi) * 10.0).epsilon(1e-12));
  // Exactly pi wraps to -pi (the interval is [-pi, pi)).
  CHECK(calib::math::WrapAngle(calib::math::kPi) == Approx(-calib::math::kPi));
  CHECK(calib::math::WrapAngle(-calib::math::kPi) == Approx(-calib::math::kPi));
}
