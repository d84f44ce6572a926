// The inner loop of every Gaussian query density (calib/density): the
// squared Mahalanobis distance ||(x - mu) U||^2 of many rows for one upper
// triangular U, compiled per instruction set like the objective passes
// (density_<isa>.cpp from density_impl.hpp) and chosen at run time with
// them: the instruction set of ActiveKernels(), so CALIB_SIMD selects both.
// Each row's value is accumulated in a fixed order that depends on the
// instruction set only, never on the rows beside it or the threads.
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

namespace calib::kernels {

// out[i] = sum_j (sum_{k <= j} (x_ik - mu_k) U_kj)^2 for rows x_i of `rows`
// (row-major, count x d). `upper` is U row-major with `stride` >= d values
// a row (a multiple of 8), zero below the diagonal and in columns [d, stride).
using UpperQuadraticForms = void (*)(const double* rows, std::size_t count, std::size_t d,
                                     const double* mu, const double* upper, std::size_t stride,
                                     double* out);

// C = A B, or C += A B with `accumulate`: A [m, k], B [k, n], C [m, n], all
// row-major with leading dimensions lda, ldb, ldc (the flow's layers and
// their gradients). Each C[i, j] is C's value (or 0) plus A[i, 0] B[0, j],
// A[i, 1] B[1, j], ... added in k order, whatever the shapes around it.
using MatrixProduct = void (*)(std::size_t m, std::size_t n, std::size_t k, const double* a,
                               std::size_t lda, const double* b, std::size_t ldb, double* c,
                               std::size_t ldc, bool accumulate);

// The flow's coupling log-scales and scales of n values: s[i] = tanh(raw[i])
// (or raw[i] when !tanh), written over raw, and scale[i] = exp(s[i]), with
// xsimd's tanh and exp (each value independent of its neighbours).
using LogScales = void (*)(double* raw, std::size_t n, bool tanh, double* scale);

struct DensityKernelTable {
  std::string_view isa;
  UpperQuadraticForms upper_quadratic_forms = nullptr;
  MatrixProduct matrix_product = nullptr;
  LogScales log_scales = nullptr;
};

// The row stride UpperQuadraticForms wants for d columns.
inline std::size_t QuadraticFormStride(std::size_t d) { return (d + 7) / 8 * 8; }

const DensityKernelTable& ActiveDensityKernels();
// Every instruction set's table this CPU runs, widest first (for tests).
std::vector<const DensityKernelTable*> AvailableDensityKernels();

}  // namespace calib::kernels
