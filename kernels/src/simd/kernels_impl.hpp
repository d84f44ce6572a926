// The template text of the objective passes, included by one source file per
// instruction set with CALIB_KERNEL_ISA defined (a namespace name) and that
// file's compiler flags selecting xsimd's default architecture.
//
// Only batch types are instantiated here (tails are padded to a whole batch
// and masked), so no scalar inline function is emitted with this file's
// instruction set: the linker cannot pick such a copy for code that runs on
// any CPU.
#ifndef CALIB_KERNEL_ISA
#error "define CALIB_KERNEL_ISA before including kernels_impl.hpp"
#endif

#include <xsimd/xsimd.hpp>

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "calib/definitions/maps.hpp"
#include "simd/batch_select.hpp"
#include "calib/kernels/kernels.hpp"

namespace calib::kernels::CALIB_KERNEL_ISA {
namespace {

using Batch = xsimd::batch<double>;
using Mask = xsimd::batch_bool<double>;
constexpr std::size_t kLanes = Batch::size;

// Lanes [0, count) of x; the rest `pad`.
inline Batch LoadPartial(const double* x, std::size_t count, double pad) {
  alignas(64) double buffer[kLanes];
  for (std::size_t k = 0; k < kLanes; ++k) buffer[k] = k < count ? x[k] : pad;
  return Batch::load_aligned(buffer);
}

// True in lanes [0, count).
inline Mask FirstLanes(std::size_t count) {
  alignas(64) double index[kLanes];
  for (std::size_t k = 0; k < kLanes; ++k) index[k] = static_cast<double>(k);
  return Batch::load_aligned(index) < Batch(static_cast<double>(count));
}

// One input column and the value its padded tail lanes take (any value for
// which the map is finite: those lanes are masked out of every sum).
struct Column {
  const double* data;
  double pad;
};

// Calls row(mask, x...) with batches of every column: over whole batches
// (mask null), then once over the padded tail with its mask.
template <typename Row, typename... Columns>
inline void ForEachBatch(std::size_t n, Row&& row, const Columns&... columns) {
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes)
    row(static_cast<const Mask*>(nullptr), Batch::load_unaligned(columns.data + i)...);
  if (i < n) {
    const std::size_t rest = n - i;
    const Mask mask = FirstLanes(rest);
    row(&mask, LoadPartial(columns.data + i, rest, columns.pad)...);
  }
}

// ForEachBatch that calls stop() after every `rows_between` rows of whole
// batches (a multiple of kLanes) and returns true, leaving the rest, as soon
// as it says so; false when every row was passed to row().
template <typename Row, typename Stop, typename... Columns>
inline bool ForEachBatchUntil(std::size_t n, std::size_t rows_between, Row&& row, Stop&& stop,
                              const Columns&... columns) {
  std::size_t i = 0;
  std::size_t next_check = rows_between;
  for (; i + kLanes <= n; i += kLanes) {
    row(static_cast<const Mask*>(nullptr), Batch::load_unaligned(columns.data + i)...);
    if (i + kLanes == next_check) {
      if (stop()) return true;
      next_check += rows_between;
    }
  }
  if (i < n) {
    const std::size_t rest = n - i;
    const Mask mask = FirstLanes(rest);
    row(&mask, LoadPartial(columns.data + i, rest, columns.pad)...);
  }
  return false;
}

// The lanes summed in lane order (a fixed order, whatever the library's
// horizontal add does).
inline double SumLanes(const Batch& x) {
  alignas(64) double lanes[kLanes];
  x.store_aligned(lanes);
  double sum = 0.0;
  for (std::size_t k = 0; k < kLanes; ++k) sum += lanes[k];
  return sum;
}

inline Batch Masked(const Batch& x, const Mask* mask) {
  return mask ? xsimd::select(*mask, x, Batch(0.0)) : x;
}

// Partial sums of a loss and of its derivatives by each parameter, one batch
// each, added in row order.
template <int kParams>
struct Sums {
  Batch value = Batch(0.0);
  Batch gradient[kParams > 0 ? kParams : 1];

  Sums() {
    for (Batch& g : gradient) g = Batch(0.0);
  }
  // dl: d loss / d output (masked), d: d output / d parameter.
  void AddGradient(const Batch& dl, const Batch* d) {
    for (int j = 0; j < kParams; ++j) gradient[j] += dl * d[j];
  }
  double Finish(double* gradient_sums) const {
    if (gradient_sums != nullptr)
      for (int j = 0; j < kParams; ++j) gradient_sums[j] = SumLanes(gradient[j]);
    return SumLanes(value);
  }
};

// ---- confidence: sum of NLL or Brier of sigmoid(m), m the map's logit.
enum class Loss { kNll, kBrier };

template <Loss kLoss>
inline Batch LossOfLogit(const Batch& m, const Batch& y) {
  return kLoss == Loss::kNll ? maps::NllOfLogit(m, y) : maps::BrierOfLogit(m, y);
}

template <class Map, Loss kLoss>
double ConfidenceSumOf(const ConfidenceColumns& rows, double gamma, const double* p,
                       double* gradient_sums) {
  constexpr int kParams = Map::kTraits.num_params;
  Sums<kParams> sums;
  const bool with_gradient = gradient_sums != nullptr;
  ForEachBatch(
      rows.n,
      [&](const Mask* mask, const Batch& l, const Batch& z, const Batch& y) {
        const Batch m = Map::Logit(p, l, z, gamma);
        sums.value += Masked(LossOfLogit<kLoss>(m, y), mask);
        if (!with_gradient) return;
        Batch dm[kParams];
        Map::Gradient(p, l, z, gamma, dm);
        const Batch s = maps::Sigmoid(m);
        // d loss / dm: NLL s - y; Brier 2 (s - y) s (1 - s).
        sums.AddGradient(Masked(kLoss == Loss::kNll ? s - y : 2.0 * (s - y) * s * (1.0 - s), mask),
                         dm);
      },
      Column{rows.logit, 0.0}, Column{rows.z, 0.0}, Column{rows.y, 0.0});
  return sums.Finish(gradient_sums);
}

// Sums<kParams> with the packed upper triangle of the Hessian beside it.
template <int kParams>
struct SumsWithHessian : Sums<kParams> {
  static constexpr int kPacked = kParams * (kParams + 1) / 2;
  Batch hessian[kPacked > 0 ? kPacked : 1];

  SumsWithHessian() {
    for (Batch& h : hessian) h = Batch(0.0);
  }
  // d2l: d2 loss / d output2 and dl: d loss / d output (both masked); d and
  // d2: the output's first and (packed) second derivatives by the parameters.
  void AddHessian(const Batch& d2l, const Batch& dl, const Batch* d, const Batch* d2) {
    int at = 0;
    for (int i = 0; i < kParams; ++i)
      for (int j = i; j < kParams; ++j, ++at) hessian[at] += d2l * d[i] * d[j] + dl * d2[at];
  }
  double Finish(double* gradient_sums, double* hessian_sums) const {
    for (int k = 0; k < kPacked; ++k) hessian_sums[k] = SumLanes(hessian[k]);
    return Sums<kParams>::Finish(gradient_sums);
  }
};

// The logit and its derivatives: in one call where the map shares its
// tanh between them (LogitGradientAndHessian), else Logit and
// GradientAndHessian; the same bits either way.
template <class Map, class = void>
struct SharesTanh : std::false_type {};
template <class Map>
struct SharesTanh<Map, std::void_t<decltype(&Map::template LogitGradientAndHessian<Batch>)>> : std::true_type {};

template <class Map>
Batch LogitWithDerivatives(const double* p, const Batch& l, const Batch& z, double gamma, Batch* dm, Batch* d2m) {
  if constexpr (SharesTanh<Map>::value) {
    return Map::LogitGradientAndHessian(p, l, z, gamma, dm, d2m);
  } else {
    Map::GradientAndHessian(p, l, z, gamma, dm, d2m);
    return Map::Logit(p, l, z, gamma);
  }
}

template <class Map, Loss kLoss>
double ConfidenceSumWithHessianOf(const ConfidenceColumns& rows, double gamma, const double* p,
                                  double* gradient_sums, double* hessian_sums) {
  constexpr int kParams = Map::kTraits.num_params;
  SumsWithHessian<kParams> sums;
  ForEachBatch(
      rows.n,
      [&](const Mask* mask, const Batch& l, const Batch& z, const Batch& y) {
        Batch dm[kParams], d2m[SumsWithHessian<kParams>::kPacked];
        const Batch m = LogitWithDerivatives<Map>(p, l, z, gamma, dm, d2m);
        // One exponential for the loss and the sigmoid (the same bits as
        // LossOfLogit and Sigmoid each computing it).
        const Batch e = xsimd::exp(-xsimd::abs(m));
        const Batch s = maps::SigmoidOfExp(m, e);
        sums.value += Masked(kLoss == Loss::kNll ? maps::NllOfLogitOfExp(m, y, e) : (s - y) * (s - y), mask);
        const Batch ds = s * (1.0 - s);
        // NLL: dl/dm = s - y, d2l/dm2 = s (1 - s). Brier (s - y)^2:
        // dl/dm = 2 (s - y) s (1 - s), d2l/dm2 = 2 s (1 - s) (s (1 - s) + (s - y) (1 - 2 s)).
        const Batch dl = Masked(kLoss == Loss::kNll ? s - y : 2.0 * (s - y) * ds, mask);
        const Batch d2l =
            Masked(kLoss == Loss::kNll ? ds : 2.0 * ds * (ds + (s - y) * (1.0 - 2.0 * s)), mask);
        sums.AddGradient(dl, dm);
        sums.AddHessian(d2l, dl, dm, d2m);
      },
      Column{rows.logit, 0.0}, Column{rows.z, 0.0}, Column{rows.y, 0.0});
  return sums.Finish(gradient_sums, hessian_sums);
}

// ConfidenceSumOf's value pass (the same additions into the same lanes, so
// the same bits), its partial mean compared with `bound` every kCheckRows
// rows (128 on AVX-512): their losses cost about 0.5-1 us, the check (the
// lanes' sum and a division) a few ns; 512 rows saved less (DA-PS's class-
// wise fits 0.950 of the time against 0.942).
template <class Map, Loss kLoss>
double ConfidenceMeanUnlessAboveOf(const ConfidenceColumns& rows, double gamma, const double* p,
                                   double bound) {
  constexpr std::size_t kCheckRows = 16 * kLanes;
  Batch value(0.0);
  const double count = static_cast<double>(rows.n);
  double partial_mean = 0.0;
  const bool above = ForEachBatchUntil(
      rows.n, kCheckRows,
      [&](const Mask* mask, const Batch& l, const Batch& z, const Batch& y) {
        value += Masked(LossOfLogit<kLoss>(Map::Logit(p, l, z, gamma), y), mask);
      },
      [&] {
        partial_mean = SumLanes(value) / count;
        return partial_mean > bound;
      },
      Column{rows.logit, 0.0}, Column{rows.z, 0.0}, Column{rows.y, 0.0});
  return above ? partial_mean : SumLanes(value) / count;
}

// ---- regression outputs (padding v = 1, d = z = r = 0).

template <class Map>
double GaussianNllSumOf(const VarianceColumns& rows, double gamma, const double* p,
                        double* gradient_sums) {
  constexpr int kParams = Map::kTraits.num_params;
  Sums<kParams> sums;
  const bool with_gradient = gradient_sums != nullptr;
  ForEachBatch(
      rows.n,
      [&](const Mask* mask, const Batch& v, const Batch& d, const Batch& z, const Batch& r) {
        const Batch raw = Map::Output(p, v, d, z, gamma);
        const Batch w = maps::FloorVariance(raw);
        sums.value += Masked(maps::GaussianNllOf(w, r, rows.yaw), mask);
        if (!with_gradient) return;
        const Batch r2 = r * r;
        const Batch dl = rows.yaw ? -0.5 / w + 0.5 * r2 : 0.5 / w - 0.5 * r2 / (w * w);
        Batch dw[kParams];
        Map::Gradient(p, v, d, z, gamma, dw);
        // Flat at the floor: no derivative there.
        sums.AddGradient(
            Masked(xsimd::select(raw > maps::kMinCalibratedVariance, dl, Batch(0.0)), mask), dw);
      },
      Column{rows.v, 1.0}, Column{rows.ego_dist, 0.0}, Column{rows.z, 0.0},
      Column{rows.residual, 0.0});
  return sums.Finish(gradient_sums);
}

template <class Map>
double GaussianNllSumWithHessianOf(const VarianceColumns& rows, double gamma, const double* p,
                                   double* gradient_sums, double* hessian_sums) {
  constexpr int kParams = Map::kTraits.num_params;
  SumsWithHessian<kParams> sums;
  ForEachBatch(
      rows.n,
      [&](const Mask* mask, const Batch& v, const Batch& d, const Batch& z, const Batch& r) {
        const Batch raw = Map::Output(p, v, d, z, gamma);
        const Batch w = maps::FloorVariance(raw);
        sums.value += Masked(maps::GaussianNllOf(w, r, rows.yaw), mask);
        const Batch r2 = r * r;
        // Variance: l = log(w) / 2 + r^2 / (2 w); concentration: l = -log(w) / 2 + w r^2 / 2.
        const Batch dl = rows.yaw ? -0.5 / w + 0.5 * r2 : 0.5 / w - 0.5 * r2 / (w * w);
        const Batch d2l = rows.yaw ? 0.5 / (w * w) : r2 / (w * w * w) - 0.5 / (w * w);
        Batch dw[kParams], d2w[SumsWithHessian<kParams>::kPacked];
        Map::GradientAndHessian(p, v, d, z, gamma, dw, d2w);
        // Flat at the floor: no derivative there.
        const Mask above = raw > maps::kMinCalibratedVariance;
        const Batch dl_used = Masked(xsimd::select(above, dl, Batch(0.0)), mask);
        const Batch d2l_used = Masked(xsimd::select(above, d2l, Batch(0.0)), mask);
        sums.AddGradient(dl_used, dw);
        sums.AddHessian(d2l_used, dl_used, dw, d2w);
      },
      Column{rows.v, 1.0}, Column{rows.ego_dist, 0.0}, Column{rows.z, 0.0},
      Column{rows.residual, 0.0});
  return sums.Finish(gradient_sums, hessian_sums);
}

// Standardised residuals of rows [begin, end) into out, and, when `cells`
// is not null, the coverage cell of each (the rule of CoverageCell in
// calib/metrics.hpp: the index in [0, cell_count) of s cells_per_unit,
// cell_count when larger, cell_count + 1 when NaN).
template <class Map, bool kWithCells>
void StandardiseRows(const VarianceColumns& rows, std::size_t begin, std::size_t end, double gamma,
                     const double* p, double* out, double cells_per_unit, std::int64_t cell_count,
                     std::int64_t* cells) {
  using IntBatch = xsimd::batch<std::int64_t>;
  std::size_t at = 0;
  const std::size_t n = end - begin;
  const Batch count(static_cast<double>(cell_count));
  ForEachBatch(
      n,
      [&](const Mask* mask, const Batch& v, const Batch& d, const Batch& z, const Batch& r) {
        const Batch w = maps::FloorVariance(Map::Output(p, v, d, z, gamma));
        const Batch abs_r = xsimd::abs(r);
        const Batch standardised = rows.yaw ? abs_r * xsimd::sqrt(w) : abs_r / xsimd::sqrt(w);
        alignas(64) double lanes[kLanes];
        alignas(64) std::int64_t cell_lanes[kLanes];
        if constexpr (kWithCells) {
          const Batch scaled = standardised * cells_per_unit;
          const Batch cell =
              xsimd::select((scaled >= Batch(0.0)) & (scaled < count), scaled,
                            xsimd::select(scaled >= count, count, count + 1.0));
          const IntBatch index = xsimd::to_int(cell);
          if (mask == nullptr) index.store_unaligned(cells + at);
          else index.store_aligned(cell_lanes);
        }
        if (mask == nullptr) {
          standardised.store_unaligned(out + at);
        } else {
          standardised.store_aligned(lanes);
          for (std::size_t k = 0; at + k < n; ++k) {
            out[at + k] = lanes[k];
            if constexpr (kWithCells) cells[at + k] = cell_lanes[k];
          }
        }
        at += kLanes;
      },
      Column{rows.v + begin, 1.0}, Column{rows.ego_dist + begin, 0.0}, Column{rows.z + begin, 0.0},
      Column{rows.residual + begin, 0.0});
}

template <class Map>
void StandardisedResidualsOf(const VarianceColumns& rows, std::size_t begin, std::size_t end,
                             double gamma, const double* p, double* out) {
  StandardiseRows<Map, false>(rows, begin, end, gamma, p, out, 0.0, 0, nullptr);
}

template <class Map>
void StandardisedResidualCellsOf(const VarianceColumns& rows, std::size_t begin, std::size_t end,
                                 double gamma, const double* p, double* out,
                                 double cells_per_unit, std::int64_t cell_count,
                                 std::int64_t* cells) {
  StandardiseRows<Map, true>(rows, begin, end, gamma, p, out, cells_per_unit, cell_count, cells);
}

// ---- the MCA objective's float32 pass (calib/kernels/kernels.hpp:
// StandardisedCellPairsF32): the same map text on float batches, twice the
// lanes of a double batch.
using FloatBatch = xsimd::batch<float>;
using Int32Batch = xsimd::batch<std::int32_t>;
constexpr std::size_t kFloatLanes = FloatBatch::size;

// The standardised residual |r| / sqrt(w) (kYaw: |r| sqrt(w), the residual
// over 1 / sqrt(kappa)) for w in [1e-13, 1e22], from the instruction set's
// estimate y of 1 / sqrt(w) (AVX-512 vrsqrt14ps, relative error < 2^-14;
// AVX and SSE rsqrtps, <= 1.5 2^-12) and one Newton step, 1 / sqrt(w) ~
// y (3 - w y^2) / 2, which leaves 1.5 e^2 of an estimate's error e (3.4
// 2^-24 at most). The step's factor (1.5 - (w / 2) y^2) and |r| y (|r| (w
// y)) are formed side by side and multiplied last: the same five roundings
// (six for yaw) as y (1.5 - (w / 2) y y) times |r|, one multiplication less
// on the pass's longest chain. The margin takes 8 u for the inverse square
// root and its roundings, and u for each of the two multiplications by |r|
// and w. It replaces a square root and a division, the two slowest
// instructions of the pass. (xsimd 8.1's own rsqrt on AVX-512 calls
// _mm512_rsqrt23_ps for float, an Intel-compiler intrinsic that GCC does not
// define, and AVX-512ER's vrsqrt28pd for double, which common CPUs lack.)
template <bool kYaw>
inline FloatBatch StandardisedF32(const FloatBatch& abs_r, const FloatBatch& w) {
#if defined(__AVX512F__)
  const FloatBatch y(_mm512_rsqrt14_ps(w));
#elif defined(__AVX__)
  const FloatBatch y(_mm256_rsqrt_ps(w));
#elif defined(__SSE__)
  const FloatBatch y(_mm_rsqrt_ps(w));
#else
  const FloatBatch y = FloatBatch(1.0f) / xsimd::sqrt(w);
#endif
  const FloatBatch step = FloatBatch(1.5f) - (FloatBatch(0.5f) * w) * (y * y);
  return (kYaw ? abs_r * (w * y) : abs_r * y) * step;
}

template <class Map, bool kYaw>
void CellPairsOfRows(const VarianceColumnsF32& rows, std::size_t begin, std::size_t end,
                     double gamma, const float* pf, float margin, float cells_per_unit,
                     std::int32_t cell_count, std::int32_t* pairs, float* standardised) {
  // The ends' factors and the slack scaled to cells: cells_per_unit is a
  // power of two, so (1 -+ m) cells_per_unit and the slack's product are
  // exact, and s (1 - m) cells_per_unit rounds as s (1 - m) scaled (no
  // subnormal arises but below the slack, where either is cell 0).
  const FloatBatch count(static_cast<float>(cell_count));
  const FloatBatch lower((1.0f - margin) * cells_per_unit), upper((1.0f + margin) * cells_per_unit);
  const FloatBatch slack(kFloatPassSlack * cells_per_unit);
  const Int32Batch undecided(2 * (cell_count + 1)), not_one(~1), zero(0);
  alignas(64) float v_lanes[kFloatLanes], z_lanes[kFloatLanes], r_lanes[kFloatLanes];
  alignas(64) float s_lanes[kFloatLanes];
  alignas(64) std::int32_t pair_lanes[kFloatLanes];
  for (std::size_t i = begin; i < end; i += kFloatLanes) {
    // (No std::min: a scalar template instantiated here could be the copy
    // the linker keeps for code that runs on any CPU.)
    const std::size_t m = end - i < kFloatLanes ? end - i : kFloatLanes;
    FloatBatch v, z, r;
    if (m == kFloatLanes) {
      v = FloatBatch::load_unaligned(rows.v + i);
      z = FloatBatch::load_unaligned(rows.z + i);
      r = FloatBatch::load_unaligned(rows.residual + i);
    } else {
      for (std::size_t k = 0; k < kFloatLanes; ++k) {
        v_lanes[k] = k < m ? rows.v[i + k] : 1.0f;
        z_lanes[k] = k < m ? rows.z[i + k] : 0.0f;
        r_lanes[k] = k < m ? rows.residual[i + k] : 0.0f;
      }
      v = FloatBatch::load_aligned(v_lanes);
      z = FloatBatch::load_aligned(z_lanes);
      r = FloatBatch::load_aligned(r_lanes);
    }
    // d is unused by the maps this pass serves (Depth has none).
    const FloatBatch w = maps::FloorVariance(Map::Output(pf, v, v, z, gamma));
    const FloatBatch s = StandardisedF32<kYaw>(xsimd::abs(r), w);
    // Cells by truncation, which is the floor for the ends' values, all
    // above -1 / cells_per_unit (a lower end below 0 is cell 0); an end at
    // or above count (+inf included) is the cell count. A gap of two cells
    // or more leaves the row undecided: a margin wider than a cell, or a
    // NaN s, whose lower end is put at cell -2^30.
    const FloatBatch lo_end = xsimd::select(s == s, s * lower - slack, FloatBatch(-1073741824.0f));
    const Int32Batch lo_cell = xsimd::to_int(xsimd::min(lo_end, count));
    const Int32Batch hi_cell = xsimd::to_int(xsimd::min(s * upper + slack, count));
    // The pair 2 lo + gap is lo + hi; a gap outside {0, 1} has a bit other
    // than the lowest. (A negative gap cannot happen but for a NaN whose
    // upper end some library's min and conversion turned into a small
    // integer.)
    const Int32Batch gap = hi_cell - lo_cell;
    const Int32Batch pair = xsimd::select((gap & not_one) != zero, undecided, lo_cell + hi_cell);
    const std::size_t at = i - begin;
    if (m == kFloatLanes) {
      pair.store_unaligned(pairs + at);
      if (standardised != nullptr) s.store_unaligned(standardised + at);
    } else {
      pair.store_aligned(pair_lanes);
      s.store_aligned(s_lanes);
      for (std::size_t k = 0; k < m; ++k) {
        pairs[at + k] = pair_lanes[k];
        if (standardised != nullptr) standardised[at + k] = s_lanes[k];
      }
    }
  }
}

template <class Map>
void StandardisedCellPairsF32Of(const VarianceColumnsF32& rows, std::size_t begin,
                                std::size_t end, double gamma, const double* p, float margin,
                                float cells_per_unit, std::int32_t cell_count,
                                std::int32_t* pairs, float* standardised) {
  constexpr int kParams = Map::kTraits.num_params;
  float pf[kParams];
  for (int j = 0; j < kParams; ++j) pf[j] = static_cast<float>(p[j]);
  if (rows.yaw)
    CellPairsOfRows<Map, true>(rows, begin, end, gamma, pf, margin, cells_per_unit, cell_count,
                               pairs, standardised);
  else
    CellPairsOfRows<Map, false>(rows, begin, end, gamma, pf, margin, cells_per_unit, cell_count,
                                pairs, standardised);
}

// ---- applying a fitted map to many rows: each batch's values stored in
// row order (a padded tail stores its valid lanes only).
inline void StoreRows(const Batch& x, const Mask* mask, std::size_t count, double* out) {
  if (mask == nullptr) {
    x.store_unaligned(out);
    return;
  }
  alignas(64) double lanes[kLanes];
  x.store_aligned(lanes);
  for (std::size_t k = 0; k < count; ++k) out[k] = lanes[k];
}

template <class Map>
void CalibratedConfidenceOf(const double* logit, const double* z, std::size_t n, double gamma,
                            const double* p, double* out) {
  std::size_t at = 0;
  ForEachBatch(
      n,
      [&](const Mask* mask, const Batch& l, const Batch& zb) {
        StoreRows(maps::Sigmoid(Map::Logit(p, l, zb, gamma)), mask, n - at, out + at);
        at += kLanes;
      },
      Column{logit, 0.0}, Column{z, 0.0});
}

template <class Map>
void CalibratedVarianceOf(const double* v, const double* ego_dist, const double* z, std::size_t n,
                          double gamma, const double* p, double* out) {
  std::size_t at = 0;
  ForEachBatch(
      n,
      [&](const Mask* mask, const Batch& vb, const Batch& d, const Batch& zb) {
        StoreRows(maps::FloorVariance(Map::Output(p, vb, d, zb, gamma)), mask, n - at, out + at);
        at += kLanes;
      },
      Column{v, 1.0}, Column{ego_dist, 0.0}, Column{z, 0.0});
}

#include "simd/bootstrap_passes.hpp"

template <std::size_t... I>
KernelTable MakeTable(std::string_view isa, std::index_sequence<I...>) {
  KernelTable t;
  t.isa = isa;
  t.lanes = kLanes;
  auto fill_confidence = [&](auto index) {
    using Map = maps::MapAt<maps::ClassificationMaps, decltype(index)::value>;
    if constexpr (Map::kTraits.kind == maps::FitKind::kSmooth) {
      t.nll[decltype(index)::value] = &ConfidenceSumOf<Map, Loss::kNll>;
      t.brier[decltype(index)::value] = &ConfidenceSumOf<Map, Loss::kBrier>;
      t.nll_hessian[decltype(index)::value] = &ConfidenceSumWithHessianOf<Map, Loss::kNll>;
      t.brier_hessian[decltype(index)::value] = &ConfidenceSumWithHessianOf<Map, Loss::kBrier>;
      t.nll_unless_above[decltype(index)::value] = &ConfidenceMeanUnlessAboveOf<Map, Loss::kNll>;
      t.brier_unless_above[decltype(index)::value] = &ConfidenceMeanUnlessAboveOf<Map, Loss::kBrier>;
      t.calibrated_confidence[decltype(index)::value] = &CalibratedConfidenceOf<Map>;
    }
  };
  (fill_confidence(std::integral_constant<std::size_t, I>{}), ...);
  return t;
}

template <std::size_t... I>
void FillRegression(KernelTable* t, std::index_sequence<I...>) {
  auto fill = [&](auto index) {
    using Map = maps::MapAt<maps::RegressionMaps, decltype(index)::value>;
    t->gaussian_nll[decltype(index)::value] = &GaussianNllSumOf<Map>;
    t->gaussian_nll_hessian[decltype(index)::value] = &GaussianNllSumWithHessianOf<Map>;
    t->standardised_residuals[decltype(index)::value] = &StandardisedResidualsOf<Map>;
    t->standardised_residual_cells[decltype(index)::value] = &StandardisedResidualCellsOf<Map>;
    t->calibrated_variance[decltype(index)::value] = &CalibratedVarianceOf<Map>;
    if constexpr (!std::is_same_v<Map, maps::DepthVarMap>)
      t->standardised_cell_pairs_f32[decltype(index)::value] = &StandardisedCellPairsF32Of<Map>;
  };
  (fill(std::integral_constant<std::size_t, I>{}), ...);
}

}  // namespace

const KernelTable& Table() {
  static const KernelTable table = [] {
    KernelTable t = MakeTable(CALIB_KERNEL_ISA_NAME, std::make_index_sequence<kNumClsMethods>{});
    FillRegression(&t, std::make_index_sequence<kNumRegMethods>{});
    t.weighted_run_sums[0] = &WeightCountsOf;
    t.weighted_run_sums[2] = &WeightedRunSumsOf<2>;
    t.weighted_run_sums[4] = &WeightedRunSumsOf<4>;
    t.weight_counts_f32 = &WeightCountsF32Of;
    t.ks_bounds = &KsBoundsOf;
    t.ks_walk = &KsWalkOf;
    t.coverage_area = &CoverageAreaOf;
    return t;
  }();
  return table;
}

}  // namespace calib::kernels::CALIB_KERNEL_ISA
