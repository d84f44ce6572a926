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
#include <utility>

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

// Rows [i, i + R) of C = (C +) A B over columns [j, j + Q kLanes). R and Q
// are compile-time constants so that the accumulators stay in registers.
template <std::size_t R, std::size_t Q>
void ProductBlock(std::size_t k, const double* a, std::size_t lda, const double* b, std::size_t ldb,
                  double* c, std::size_t ldc, bool accumulate) {
  Batch acc[R][Q];
  for (std::size_t r = 0; r < R; ++r)
    for (std::size_t q = 0; q < Q; ++q)
      acc[r][q] = accumulate ? Batch::load_unaligned(c + r * ldc + q * kLanes) : Batch(0.0);
  for (std::size_t kk = 0; kk < k; ++kk) {
    const double* row = b + kk * ldb;
    Batch column[Q];
    for (std::size_t q = 0; q < Q; ++q) column[q] = Batch::load_unaligned(row + q * kLanes);
    for (std::size_t r = 0; r < R; ++r) {
      const Batch x(a[r * lda + kk]);
      for (std::size_t q = 0; q < Q; ++q) acc[r][q] = xsimd::fma(x, column[q], acc[r][q]);
    }
  }
  for (std::size_t r = 0; r < R; ++r)
    for (std::size_t q = 0; q < Q; ++q) acc[r][q].store_unaligned(c + r * ldc + q * kLanes);
}

// Every row of one block of Q batches of columns.
template <std::size_t Q>
void ProductColumns(std::size_t m, std::size_t k, const double* a, std::size_t lda, const double* b,
                    std::size_t ldb, double* c, std::size_t ldc, bool accumulate) {
  std::size_t i = 0;
  for (; i + kTileRows <= m; i += kTileRows)
    ProductBlock<kTileRows, Q>(k, a + i * lda, lda, b, ldb, c + i * ldc, ldc, accumulate);
  for (; i < m; ++i) ProductBlock<1, Q>(k, a + i * lda, lda, b, ldb, c + i * ldc, ldc, accumulate);
}

// The columns beyond the last whole batch, one at a time, in the same
// order of k.
void ProductTail(std::size_t m, std::size_t from, std::size_t n, std::size_t k, const double* a,
                 std::size_t lda, const double* b, std::size_t ldb, double* c, std::size_t ldc,
                 bool accumulate) {
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = from; j < n; ++j) {
      double sum = accumulate ? c[i * ldc + j] : 0.0;
      for (std::size_t kk = 0; kk < k; ++kk) sum = xsimd::fma(Batch(a[i * lda + kk]), Batch(b[kk * ldb + j]), Batch(sum)).get(0);
      c[i * ldc + j] = sum;
    }
}

void MatrixProductOf(std::size_t m, std::size_t n, std::size_t k, const double* a, std::size_t lda,
                     const double* b, std::size_t ldb, double* c, std::size_t ldc, bool accumulate) {
  const std::size_t whole = n / kLanes * kLanes;
  std::size_t j = 0;
  for (; j + kBlockColumns <= whole; j += kBlockColumns)
    ProductColumns<kBlockBatches>(m, k, a, lda, b + j, ldb, c + j, ldc, accumulate);
  for (; j < whole; j += kLanes) ProductColumns<1>(m, k, a, lda, b + j, ldb, c + j, ldc, accumulate);
  if (whole < n) ProductTail(m, whole, n, k, a, lda, b, ldb, c, ldc, accumulate);
}

void LogScalesOf(double* raw, std::size_t n, bool tanh, double* scale) {
  auto one = [&](Batch x) {
    const Batch s = tanh ? xsimd::tanh(x) : x;
    return std::pair<Batch, Batch>(s, xsimd::exp(s));
  };
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    const auto [s, e] = one(Batch::load_unaligned(raw + i));
    s.store_unaligned(raw + i);
    e.store_unaligned(scale + i);
  }
  if (i < n) {  // the tail padded to a whole batch (the padding is discarded)
    alignas(64) double in[kLanes] = {}, out_s[kLanes], out_e[kLanes];
    for (std::size_t l = 0; l < n - i; ++l) in[l] = raw[i + l];
    const auto [s, e] = one(Batch::load_aligned(in));
    s.store_aligned(out_s);
    e.store_aligned(out_e);
    for (std::size_t l = 0; l < n - i; ++l) {
      raw[i + l] = out_s[l];
      scale[i + l] = out_e[l];
    }
  }
}

}  // namespace

const DensityKernelTable& DensityTable() {
  static const DensityKernelTable table{CALIB_KERNEL_ISA_NAME, &UpperQuadraticFormsOf, &MatrixProductOf,
                                        &LogScalesOf};
  return table;
}

}  // namespace calib::kernels::CALIB_KERNEL_ISA
