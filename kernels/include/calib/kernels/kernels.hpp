// The per-row passes of the fit objectives and of applying a fitted map,
// compiled once per instruction set (kernels_<isa>.cpp) from one template
// text (kernels_impl.hpp) and chosen at run time by the CPU's features
// (kernel_dispatch.cpp). Each pass reads contiguous columns, evaluates the
// map definitions of calib/definitions/maps.hpp on SIMD batches, and
// accumulates in double in a fixed order: the same inputs give the same bits
// on one instruction set, whatever the thread count.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "calib/definitions/maps.hpp"

namespace calib::kernels {

// Rows of one confidence fit: logit, standardised density z (zeros when
// unused) and the outcome y in {0, 1}.
struct ConfidenceColumns {
  const double* logit = nullptr;
  const double* z = nullptr;
  const double* y = nullptr;
  std::size_t n = 0;
};

// Rows of one regression output: predicted v (sigma^2, or kappa for yaw), ego
// distance and z (zeros when unused), and the residual gt - mu.
struct VarianceColumns {
  const double* v = nullptr;
  const double* ego_dist = nullptr;
  const double* z = nullptr;
  const double* residual = nullptr;
  std::size_t n = 0;
  bool yaw = false;
};

// Sum over rows of the per-row loss of a smooth map; when `gradient_sums` is
// not null it receives the sums of the loss's derivatives by each parameter.
using ConfidenceSum = double (*)(const ConfidenceColumns& rows, double gamma, const double* params,
                                 double* gradient_sums);
// The mean of ConfidenceSum's loss (its sum over rows.n), unless it is above
// `bound`: then some number above bound, found as soon as a partial mean
// passes it. Both losses are non-negative on every row (the NLL for labels in
// [0, 1], in floating point too), and the partial sums grow only, so a
// partial mean above bound proves the whole one is. Rows are summed in
// ConfidenceSum's order into the same lanes: a mean at or below bound has the
// bits of ConfidenceSum(rows, gamma, params, nullptr) / rows.n. (Differential
// evolution compares a trial with its target's energy only, and keeps the
// trial, and so needs its energy, only when it is at or below.)
using ConfidenceMeanUnlessAbove = double (*)(const ConfidenceColumns& rows, double gamma,
                                             const double* params, double bound);
// Sum over rows of the Gaussian NLL of the floored calibrated output, with
// the sums of its derivatives when `gradient_sums` is not null.
using VarianceNllSum = double (*)(const VarianceColumns& rows, double gamma, const double* params,
                                  double* gradient_sums);
// The sums of the loss, of its gradient and of its Hessian by the parameters
// (the packed upper triangle, maps::PackedIndex), for the Newton steps of the
// auto fitter: d2L/dm2 dm dm' + dL/dm d2m, with the map's Hessian of m (or
// of the calibrated output w). Its value and gradient are those of the sums
// above up to the order of the additions.
using ConfidenceSumWithHessian = double (*)(const ConfidenceColumns& rows, double gamma,
                                            const double* params, double* gradient_sums,
                                            double* hessian_sums);
using VarianceNllSumWithHessian = double (*)(const VarianceColumns& rows, double gamma,
                                             const double* params, double* gradient_sums,
                                             double* hessian_sums);
// |residual| standardised by the floored calibrated output, rows [begin, end)
// into out[0, end - begin): |r| / sqrt(w), or |r| sqrt(w) for a concentration.
using StandardisedResiduals = void (*)(const VarianceColumns& rows, std::size_t begin,
                                       std::size_t end, double gamma, const double* params,
                                       double* out);

// StandardisedResiduals, and into cells[0, end - begin) each one's cell of a
// table of cell_count cells per `cells_per_unit` (a power of two):
// floor(s cells_per_unit) when that is in [0, cell_count), cell_count when
// it is larger (+inf included), cell_count + 1 for NaN.
using StandardisedResidualCells = void (*)(const VarianceColumns& rows, std::size_t begin,
                                           std::size_t end, double gamma, const double* params,
                                           double* out, double cells_per_unit,
                                           std::int64_t cell_count, std::int64_t* cells);

// Rows of one regression output rounded to float32, for the first pass of the
// MCA objective (TS and DA-TS): v, z and the residual.
struct VarianceColumnsF32 {
  const float* v = nullptr;
  const float* z = nullptr;
  const float* residual = nullptr;
  std::size_t n = 0;
  bool yaw = false;
};

// The absolute slack of the float32 pass's intervals: it covers results that
// underflow (every other error is relative).
inline constexpr float kFloatPassSlack = 1e-37f;

// The MCA objective's float32 pass over rows [begin, end): each row's
// standardised residual s computed as StandardisedResiduals does, in float
// arithmetic (the map's parameters and gamma rounded to float), widened to
// [lo, hi] = [max(0, s (1 - margin) - kFloatPassSlack), s (1 + margin) +
// kFloatPassSlack]; into pairs[0, end - begin) the cells of lo and hi (cells
// as StandardisedResidualCells: cell_count + 1 for NaN) as 2 lo_cell +
// (hi_cell - lo_cell) when hi_cell - lo_cell <= 1, else 2 (cell_count + 1),
// the NaN cell's. When `margin` bounds the float pass's relative error
// against the double pass, the double pass's residual lies in [lo, hi], so a
// pair of cells of one bucket settles the row's bucket without it.
// `standardised` (may be null) receives s.
using StandardisedCellPairsF32 = void (*)(const VarianceColumnsF32& rows, std::size_t begin,
                                          std::size_t end, double gamma, const double* params,
                                          float margin, float cells_per_unit,
                                          std::int32_t cell_count, std::int32_t* pairs,
                                          float* standardised);

// A smooth confidence map applied to rows [0, n): out[i] = sigmoid(m), m the
// map's logit of logit[i] and z[i] (z is read for every map; zeros when the
// map ignores it). A row's value does not depend on the rows beside it.
using CalibratedConfidence = void (*)(const double* logit, const double* z, std::size_t n,
                                      double gamma, const double* params, double* out);
// A variance map applied to one output's rows [0, n): out[i] the floored
// calibrated output of v[i], ego_dist[i] and z[i] (both read for every map;
// zeros when unused).
using CalibratedVariance = void (*)(const double* v, const double* ego_dist, const double* z,
                                    std::size_t n, double gamma, const double* params,
                                    double* out);

// A sparse cells x frames table of the bootstrap's per-frame sums (libcalib's
// bootstrap statistics): cell c's entries are [start[c], start[c + 1]),
// each a frame and `width` values (width 0: none, each entry counts once).
struct WeightedRuns {
  const std::int64_t* start = nullptr;  // cells + 1
  std::int64_t cells = 0;
  const std::int32_t* frame = nullptr;
  const double* value = nullptr;
  int width = 0;
};
// Resamples summed at once: weights[f * kRunLanes + j] is frame f's weight
// in resample j of a block.
inline constexpr std::size_t kRunLanes = 8;
// out[(c * max(width, 1) + v) * kRunLanes + j] = the sum over cell c's
// entries, in order, of value v times the entry's frame weight in lane j
// (width 0: of the weight). Products, then sums, each rounded (no fused
// multiply-add): every instruction set gives the same bits.
using WeightedRunSums = void (*)(const WeightedRuns& runs, const double* weights, double* out);
inline constexpr int kMaxRunWidth = 4;
// WeightedRunSums of a width-0 table from float weights (the same counts as
// floats, weights[f * kRunLanes + j]), out in double: exact, and so the same
// numbers, where every cell's count stays below 2^24 (the caller checks);
// half the weights' bytes, which is what the pass waits for.
using WeightCountsF32 = void (*)(const WeightedRuns& runs, const float* weights, double* out);

// The bootstrap's KS statistic (libcalib/src/bootstrap.cpp): a class's true
// positives in M^2 order, their frames, bands and chi-square CDF.
struct KsRows {
  const std::int32_t* frame = nullptr;
  const std::int32_t* band = nullptr;
  const double* cdf = nullptr;
};
// For blocks k < blocks of those rows, in each lane: with C = count[k *
// stride + j] and C' = count[(k + 1) * stride + j] the weighted rows before
// and after block k, and F, F' the CDF of its first and last row,
// best[j] = max(best[j], C' - n F', n F - C) (the end rows' terms) and
// bound[k * kRunLanes + j] = max(C' - n F, n F' - C) (a bound of every row's).
using KsBoundsPass = void (*)(const double* count, std::size_t stride, std::int64_t blocks,
                              const double* first_cdf, const double* last_cdf, const double* n,
                              double* best, double* bound);
// Rows [begin, end) selected at `band` (their band above it) in order, from
// the weighted count count_before: after a row of weight w the count is C,
// and best[j] = max(best[j], C - n F, n F - (C - w)).
using KsWalkPass = void (*)(const KsRows& rows, std::int64_t begin, std::int64_t end, int band,
                            const double* weights, const double* count_before, const double* n,
                            double* best);
// The miscalibration area of coverage counts (bucket q's count in lane j at
// counts[q * kRunLanes + j], n[j] residuals) at `levels`: the segments of
// calib::MiscalibrationSegment over the offsets C_q - n p_q, C the
// cumulative counts, divided by n.
using CoverageAreaPass = void (*)(const double* counts, const double* levels, std::size_t num_levels,
                                  bool toolbox, const double* n, double* area);

inline constexpr std::size_t kNumClsMethods = maps::ClassificationMaps::kSize;
inline constexpr std::size_t kNumRegMethods = maps::RegressionMaps::kSize;

struct KernelTable {
  std::string_view isa;  // "avx512", "avx2", "sse2" or "generic"
  std::size_t lanes = 1;  // doubles per batch
  // Indexed by method; null for the methods that are not smooth.
  std::array<ConfidenceSum, kNumClsMethods> nll{};
  std::array<ConfidenceSum, kNumClsMethods> brier{};
  std::array<ConfidenceMeanUnlessAbove, kNumClsMethods> nll_unless_above{};
  std::array<ConfidenceMeanUnlessAbove, kNumClsMethods> brier_unless_above{};
  std::array<VarianceNllSum, kNumRegMethods> gaussian_nll{};
  std::array<ConfidenceSumWithHessian, kNumClsMethods> nll_hessian{};
  std::array<ConfidenceSumWithHessian, kNumClsMethods> brier_hessian{};
  std::array<VarianceNllSumWithHessian, kNumRegMethods> gaussian_nll_hessian{};
  std::array<StandardisedResiduals, kNumRegMethods> standardised_residuals{};
  std::array<StandardisedResidualCells, kNumRegMethods> standardised_residual_cells{};
  // TS and DA-TS only (null for Depth, whose a d + b can cancel: no relative
  // error bound holds for it).
  std::array<StandardisedCellPairsF32, kNumRegMethods> standardised_cell_pairs_f32{};
  // Applying a fitted map: null for the confidence methods that are not
  // smooth (their tables are looked up row by row).
  std::array<CalibratedConfidence, kNumClsMethods> calibrated_confidence{};
  std::array<CalibratedVariance, kNumRegMethods> calibrated_variance{};
  // The bootstrap's weighted sums, indexed by width (null for widths 1, 3).
  std::array<WeightedRunSums, kMaxRunWidth + 1> weighted_run_sums{};
  WeightCountsF32 weight_counts_f32 = nullptr;
  KsBoundsPass ks_bounds = nullptr;
  KsWalkPass ks_walk = nullptr;
  CoverageAreaPass coverage_area = nullptr;
};

// The table of the widest instruction set this CPU runs, chosen on first use;
// CALIB_SIMD=avx512|avx2|sse2 in the environment asks for a narrower one (for
// comparisons; an instruction set the CPU lacks, or an unknown name, is
// refused with calib::Error).
const KernelTable& ActiveKernels();

// Every table this build holds that the CPU can run, widest first.
std::vector<const KernelTable*> AvailableKernels();

}  // namespace calib::kernels
