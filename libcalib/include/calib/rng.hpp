// A small, fully specified random generator (xoshiro256** seeded through
// splitmix64) with its own distributions. The standard library's
// distributions are implementation-defined, so results drawn with them could
// change with the compiler; these give the same bits everywhere.
#pragma once

#include <cstdint>

namespace calib {

class Rng {
 public:
  // Independent streams for the same seed: stream k of seed s never overlaps
  // stream j != k in practice (distinct splitmix64 seeds).
  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0);

  std::uint64_t NextU64();
  // Uniform on [0, 1) with 53 random bits.
  double Uniform();
  // Uniform on [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n >= 1 (unbiased, by rejection).
  std::uint64_t UniformInt(std::uint64_t n);
  // Uniform integer in [0, n), n >= 1, unbiased, by Lemire's multiply and
  // reject: the high word of a 64 x 64-bit product, no division but in the
  // rare rejection test (the bootstrap draws tens of millions of frames; a
  // 64-bit modulo a draw was most of that). Not the same values as
  // UniformInt, which stays as it is for what it already draws.
  std::uint64_t Below(std::uint64_t n);
  // Standard normal (Box-Muller; the second value is kept for the next call).
  double Normal();
  double Normal(double mean, double sd) { return mean + sd * Normal(); }
  // Poisson(lambda) by inversion; lambda <= 500.
  int Poisson(double lambda);
  // Gamma(shape, 1) by Marsaglia and Tsang.
  double Gamma(double shape);
  double Beta(double a, double b);

 private:
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace calib
