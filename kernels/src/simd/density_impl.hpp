// The template text of the density passes, included by one source file per
// instruction set with CALIB_KERNEL_ISA defined, as kernels_impl.hpp is (and
// with its rule: only batch types and functions of this file's anonymous
// namespace are instantiated here, so no inline function compiled for this
// instruction set can be picked by the linker for code that runs anywhere).
#ifndef CALIB_KERNEL_ISA
#error "define CALIB_KERNEL_ISA before including density_impl.hpp"
#endif

#include <xsimd/xsimd.hpp>

#include <cstddef>

#include "calib/kernels/density_kernels.hpp"

namespace calib::kernels::CALIB_KERNEL_ISA {
namespace {

using Batch = xsimd::batch<double>;
constexpr std::size_t kLanes = Batch::size;
// Column blocks of kBlockBatches batches and tiles of kTileRows rows: the
// accumulators (rows x batches) stay in registers (16 of the 32 zmm on
// AVX-512, 8 of 16 registers elsewhere).
constexpr std::size_t kBlockBatches = kLanes >= 8 ? 4 : 2;
constexpr std::size_t kTileRows = 4;
constexpr std::size_t kBlockColumns = kBlockBatches * kLanes;

inline std::size_t Smaller(std::size_t a, std::size_t b) { return a < b ? a : b; }

// Tiles of R rows (R = kTileRows, or 1 for the last rows): for each block
// of columns [j0, j0 + kBlockColumns), y = sum over k < j0 + kBlockColumns
// of (x_k - mu_k) U[k, j0 ...] (U is zero below its diagonal), then the
// squares of y summed lane by lane; the lanes are added in order at the end.
// x_k - mu_k is formed where it is used (the same double each time), so any
// D works without a buffer.
template <std::size_t R>
void Tile(const double* rows, std::size_t d, const double* mu, const double* upper,
          std::size_t stride, double* out) {
  Batch squares[R];
  for (std::size_t r = 0; r < R; ++r) squares[r] = Batch(0.0);
  for (std::size_t j0 = 0; j0 < stride; j0 += kBlockColumns) {
    const std::size_t batches = Smaller(kBlockBatches, (stride - j0) / kLanes);
    const std::size_t k_end = Smaller(d, j0 + batches * kLanes);
    Batch acc[R][kBlockBatches];
    for (std::size_t r = 0; r < R; ++r)
      for (std::size_t b = 0; b < kBlockBatches; ++b) acc[r][b] = Batch(0.0);
    if (batches == kBlockBatches) {
      for (std::size_t k = 0; k < k_end; ++k) {
        const double* u = upper + k * stride + j0;
        Batch column[kBlockBatches];
        for (std::size_t b = 0; b < kBlockBatches; ++b) column[b] = Batch::load_aligned(u + b * kLanes);
        for (std::size_t r = 0; r < R; ++r) {
          const Batch x(rows[r * d + k] - mu[k]);
          for (std::size_t b = 0; b < kBlockBatches; ++b) acc[r][b] = xsimd::fma(x, column[b], acc[r][b]);
        }
      }
    } else {
      for (std::size_t k = 0; k < k_end; ++k) {
        const double* u = upper + k * stride + j0;
        for (std::size_t b = 0; b < batches; ++b) {
          const Batch column = Batch::load_aligned(u + b * kLanes);
          for (std::size_t r = 0; r < R; ++r) acc[r][b] = xsimd::fma(Batch(rows[r * d + k] - mu[k]), column, acc[r][b]);
        }
      }
    }
    for (std::size_t r = 0; r < R; ++r)
      for (std::size_t b = 0; b < batches; ++b) squares[r] = xsimd::fma(acc[r][b], acc[r][b], squares[r]);
  }
  for (std::size_t r = 0; r < R; ++r) {
    alignas(64) double lanes[kLanes];
    squares[r].store_aligned(lanes);
    double sum = 0;
    for (std::size_t l = 0; l < kLanes; ++l) sum += lanes[l];
    out[r] = sum;
  }
}

void UpperQuadraticFormsOf(const double* rows, std::size_t count, std::size_t d, const double* mu,
                           const double* upper, std::size_t stride, double* out) {
  std::size_t i = 0;
  for (; i + kTileRows <= count; i += kTileRows) Tile<kTileRows>(rows + i * d, d, mu, upper, stride, out + i);
  for (; i < count; ++i) Tile<1>(rows + i * d, d, mu, upper, stride, out + i);
}

}  // namespace

const DensityKernelTable& DensityTable() {
  static const DensityKernelTable table{CALIB_KERNEL_ISA_NAME, &UpperQuadraticFormsOf};
  return table;
}

}  // namespace calib::kernels::CALIB_KERNEL_ISA
