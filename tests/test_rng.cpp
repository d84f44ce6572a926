#include <catch2/catch.hpp>
#include <cmath>

#include "calib/rng.hpp"

using calib::Rng;

TEST_CASE("the generator is a fixed function of seed and stream", "[rng]") {
  Rng a(42), b(42), c(43), d(42, 1);
  const auto first = a.NextU64();
  CHECK(first == b.NextU64());
  CHECK(first != c.NextU64());
  CHECK(first != d.NextU64());
}

TEST_CASE("distributions have their moments", "[rng]") {
  Rng rng(5);
  const int n = 200000;
  double sum = 0, sum2 = 0, pois = 0, gam = 0, beta = 0, uni = 0;
  for (int i = 0; i < n; ++i) {
    const double z = rng.Normal();
    sum += z;
    sum2 += z * z;
    pois += rng.Poisson(7.5);
    gam += rng.Gamma(2.5);
    beta += rng.Beta(6.0, 2.5);
    uni += rng.Uniform();
  }
  // Tolerances are about five standard errors.
  CHECK(std::abs(sum / n) < 0.012);
  CHECK(std::abs(sum2 / n - 1.0) < 0.016);
  CHECK(std::abs(pois / n - 7.5) < 0.031);
  CHECK(std::abs(gam / n - 2.5) < 0.018);
  CHECK(std::abs(beta / n - 6.0 / 8.5) < 0.0016);
  CHECK(std::abs(uni / n - 0.5) < 0.0033);
  for (int i = 0; i < 1000; ++i) CHECK(rng.UniformInt(3) < 3);
}
