// The largest absolute error of xsimd's float tanh over every finite float,
// against the double tanh, in units of float's unit roundoff u = 2^-24, and
// a hash of all its results (so two builds can be compared bit for bit).
//
// The MCA objective's float32 pass takes this error as at most 1.35u
// (FloatPassMargin, objectives/src/variance_objectives.cpp). It is built once
// per x86-64 instruction set as the kernels are, the AVX-512 one with the
// fused polynomials of kernels/src/simd/xsimd_avx512_fma.hpp; run each (about
// 40 s): build/bin/calib_float_tanh_error_{sse2,avx2,avx512}.
#if defined(CALIB_TANH_CHECK_AVX512)
#include "simd/xsimd_avx512_fma.hpp"
#endif
#include <xsimd/xsimd.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

int main() {
  using Batch = xsimd::batch<float>;
  constexpr std::size_t kLanes = Batch::size;
  double worst = 0.0;
  float worst_at = 0.0f;
  std::uint64_t hash = 1469598103934665603ull;  // FNV-1a over the result bits
  alignas(64) float in[kLanes], out[kLanes];
  for (std::uint64_t bits = 0; bits < (std::uint64_t{1} << 32); bits += kLanes) {
    for (std::size_t k = 0; k < kLanes; ++k) {
      const auto b = static_cast<std::uint32_t>(bits + k);
      std::memcpy(&in[k], &b, sizeof b);
      if (!std::isfinite(in[k])) in[k] = 0.0f;
    }
    xsimd::tanh(Batch::load_aligned(in)).store_aligned(out);
    for (std::size_t k = 0; k < kLanes; ++k) {
      const double error = std::fabs(static_cast<double>(out[k]) - std::tanh(static_cast<double>(in[k])));
      if (error / 0x1p-24 > worst) {
        worst = error / 0x1p-24;
        worst_at = in[k];
      }
      std::uint32_t o;
      std::memcpy(&o, &out[k], sizeof o);
      hash = (hash ^ o) * 1099511628211ull;
    }
  }
  std::printf("%s: largest error %.4f u at %.9g; results hash %016llx\n", xsimd::default_arch::name(),
              worst, static_cast<double>(worst_at), static_cast<unsigned long long>(hash));
  return worst <= 1.35 ? 0 : 1;
}
