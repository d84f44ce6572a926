#include "calib/fitters/sobol.hpp"

#include <cassert>
#include <cstdint>

#include "calib/error.hpp"

namespace calib {
namespace {

// Joe & Kuo (2008) direction numbers for dimensions 2..16: degree s of the
// primitive polynomial, its coefficients a, and initial m_1..m_s.
struct Direction {
  int s;
  unsigned a;
  unsigned m[6];
};
constexpr Direction kDirections[] = {
    {1, 0, {1}},           {2, 1, {1, 3}},         {3, 1, {1, 3, 1}},
    {3, 2, {1, 1, 1}},     {4, 1, {1, 1, 3, 3}},   {4, 4, {1, 3, 5, 13}},
    {5, 2, {1, 1, 5, 5, 17}},  {5, 4, {1, 1, 5, 5, 5}},   {5, 7, {1, 1, 7, 11, 19}},
    {5, 11, {1, 1, 5, 1, 1}},  {5, 13, {1, 1, 1, 3, 11}}, {5, 14, {1, 3, 5, 5, 31}},
    {6, 1, {1, 3, 3, 9, 7, 49}}, {6, 13, {1, 1, 1, 15, 21, 21}}, {6, 16, {1, 3, 1, 13, 27, 49}},
};
constexpr int kBits = 32;

std::vector<std::uint32_t> DirectionNumbers(int d) {
  std::vector<std::uint32_t> v(kBits);
  if (d == 0) {
    for (int i = 0; i < kBits; ++i) v[i] = 1u << (kBits - 1 - i);
    return v;
  }
  const Direction& dir = kDirections[d - 1];
  const int s = dir.s;
  for (int i = 0; i < kBits; ++i) {
    if (i < s) {
      v[i] = dir.m[i] << (kBits - 1 - i);
    } else {
      std::uint32_t value = v[i - s] ^ (v[i - s] >> s);
      for (int k = 1; k < s; ++k)
        if ((dir.a >> (s - 1 - k)) & 1u) value ^= v[i - k];
      v[i] = value;
    }
  }
  return v;
}

std::vector<double> Generate(int n, int dim, const std::vector<std::uint32_t>& shifts) {
  if (dim < 1 || dim > kMaxSobolDimension) {
    ThrowUsage("Sobol initialisation supports 1 to 16 parameters; use latinhypercube");
  }
  std::vector<double> out(static_cast<size_t>(n) * static_cast<size_t>(dim));
  for (int d = 0; d < dim; ++d) {
    const auto v = DirectionNumbers(d);
    std::uint32_t x = 0;
    for (int i = 0; i < n; ++i) {
      if (i > 0) {
        // Gray-code order: flip the direction number of the lowest zero bit of i - 1.
        int c = 0;
        for (std::uint32_t k = static_cast<std::uint32_t>(i - 1); k & 1u; k >>= 1) ++c;
        x ^= v[static_cast<size_t>(c)];
      }
      out[static_cast<size_t>(i) * dim + d] =
          static_cast<double>(x ^ shifts[static_cast<size_t>(d)]) * 0x1.0p-32;
    }
  }
  return out;
}

}  // namespace

std::vector<double> ScrambledSobol(int n, int dim, Rng& rng) {
  std::vector<std::uint32_t> shifts(static_cast<size_t>(dim));
  for (auto& s : shifts) s = static_cast<std::uint32_t>(rng.NextU64() >> 32);
  return Generate(n, dim, shifts);
}

std::vector<double> SobolPoints(int n, int dim) {
  return Generate(n, dim, std::vector<std::uint32_t>(static_cast<size_t>(dim), 0u));
}

}  // namespace calib
