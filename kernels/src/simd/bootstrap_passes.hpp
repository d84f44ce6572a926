// The bootstrap's passes over a block of resamples (kernels.hpp,
// WeightedRunSums, KsBoundsPass, KsWalkPass, CoverageAreaPass) on batches:
// part of kernels_impl.hpp's template text, included inside its namespace,
// where Batch is the instruction set's batch of doubles. Every lane is one
// resample, computed with the same operations in the same order on every
// instruction set (mul and add, never fused; max as maxpd).
#pragma once

constexpr std::size_t kRunBatches = kRunLanes / kLanes;
static_assert(kRunLanes % kLanes == 0, "a block of resamples is whole batches");

inline void LoadLanes(const double* x, Batch* out) {
  for (std::size_t i = 0; i < kRunBatches; ++i) out[i] = Batch::load_unaligned(x + i * kLanes);
}
inline void StoreLanes(const Batch* x, double* out) {
  for (std::size_t i = 0; i < kRunBatches; ++i) x[i].store_unaligned(out + i * kLanes);
}

// Width 0: the weights of a cell's entries added in four chains (entry e
// into chain e mod 4, then the chains in order), so that an addition's
// latency does not bound the pass; the sums are of integers, exact in any
// order.
// On doubles (B = Batch) or floats (B = CountBatch below, exact while the
// sums stay below 2^24), widened to double.
template <typename B>
void WeightCountsAs(const WeightedRuns& runs, const typename B::value_type* weights, double* out) {
  using T = typename B::value_type;
  constexpr std::size_t kStep = B::size, kBatches = kRunLanes / B::size;
  static_assert(kRunLanes % B::size == 0, "a block of resamples is whole batches");
  constexpr std::int64_t kChains = 4;
  for (std::int64_t c = 0; c < runs.cells; ++c) {
    B sums[kChains][kBatches];
    for (auto& chain : sums)
      for (B& b : chain) b = B(T(0));
    const std::int64_t begin = runs.start[c], end = runs.start[c + 1];
    std::int64_t e = begin;
    for (; e + kChains <= end; e += kChains) {
      for (std::int64_t k = 0; k < kChains; ++k) {
        const T* w = weights + static_cast<std::size_t>(runs.frame[e + k]) * kRunLanes;
        for (std::size_t i = 0; i < kBatches; ++i) sums[k][i] += B::load_unaligned(w + i * kStep);
      }
    }
    for (std::int64_t k = 0; e < end; ++e, ++k) {
      const T* w = weights + static_cast<std::size_t>(runs.frame[e]) * kRunLanes;
      for (std::size_t i = 0; i < kBatches; ++i) sums[k][i] += B::load_unaligned(w + i * kStep);
    }
    alignas(64) T total[kRunLanes];
    for (std::size_t i = 0; i < kBatches; ++i)
      ((sums[0][i] + sums[1][i]) + (sums[2][i] + sums[3][i])).store_aligned(total + i * kStep);
    double* cell = out + static_cast<std::size_t>(c) * kRunLanes;
    for (std::size_t j = 0; j < kRunLanes; ++j) cell[j] = static_cast<double>(total[j]);
  }
}

// The block's float lanes: one batch of kRunLanes floats where the
// instruction set has one that size (AVX-512 uses AVX2's), else several.
using CountBatch = std::conditional_t<std::is_void_v<xsimd::make_sized_batch_t<float, kRunLanes>>,
                                      xsimd::batch<float>, xsimd::make_sized_batch_t<float, kRunLanes>>;

inline void WeightCountsOf(const WeightedRuns& runs, const double* weights, double* out) {
  WeightCountsAs<Batch>(runs, weights, out);
}
inline void WeightCountsF32Of(const WeightedRuns& runs, const float* weights, double* out) {
  WeightCountsAs<CountBatch>(runs, weights, out);
}

// Width 1 or more: one cell's sums in registers, kRunLanes lanes of each
// value in batches, the entries in order.
template <int Width>
void WeightedRunSumsOf(const WeightedRuns& runs, const double* weights, double* out) {
  constexpr std::size_t kValues = Width;
  constexpr std::size_t kBatches = kRunBatches;
  static_assert(Width >= 1, "width 0 is WeightCountsOf");
  for (std::int64_t c = 0; c < runs.cells; ++c) {
    Batch sums[kValues][kBatches];
    for (auto& value_sums : sums)
      for (Batch& b : value_sums) b = Batch(0.0);
    for (std::int64_t e = runs.start[c]; e < runs.start[c + 1]; ++e) {
      const double* w = weights + static_cast<std::size_t>(runs.frame[e]) * kRunLanes;
      Batch wb[kBatches];
      for (std::size_t i = 0; i < kBatches; ++i) wb[i] = Batch::load_unaligned(w + i * kLanes);
      const double* value = runs.value + static_cast<std::size_t>(e) * Width;
      for (std::size_t v = 0; v < kValues; ++v) {
        const Batch x(value[v]);
        for (std::size_t i = 0; i < kBatches; ++i) sums[v][i] += x * wb[i];
      }
    }
    double* cell = out + static_cast<std::size_t>(c) * kValues * kRunLanes;
    for (std::size_t v = 0; v < kValues; ++v)
      for (std::size_t i = 0; i < kBatches; ++i) sums[v][i].store_unaligned(cell + v * kRunLanes + i * kLanes);
  }
}

void KsBoundsOf(const double* count, std::size_t stride, std::int64_t blocks, const double* first_cdf,
                const double* last_cdf, const double* n, double* best, double* bound) {
  Batch nb[kRunBatches], top[kRunBatches];
  LoadLanes(n, nb);
  LoadLanes(best, top);
  for (std::int64_t k = 0; k < blocks; ++k) {
    const double* before = count + static_cast<std::size_t>(k) * stride;
    const double* after = before + stride;
    const Batch first(first_cdf[k]), last(last_cdf[k]);
    for (std::size_t i = 0; i < kRunBatches; ++i) {
      const Batch b = Batch::load_unaligned(before + i * kLanes), a = Batch::load_unaligned(after + i * kLanes);
      top[i] = xsimd::max(top[i], xsimd::max(a - nb[i] * last, nb[i] * first - b));
      xsimd::max(a - nb[i] * first, nb[i] * last - b)
          .store_unaligned(bound + static_cast<std::size_t>(k) * kRunLanes + i * kLanes);
    }
  }
  StoreLanes(top, best);
}

void KsWalkOf(const KsRows& rows, std::int64_t begin, std::int64_t end, int band, const double* weights,
              const double* count_before, const double* n, double* best) {
  Batch c[kRunBatches], nb[kRunBatches], top[kRunBatches];
  LoadLanes(count_before, c);
  LoadLanes(n, nb);
  LoadLanes(best, top);
  for (std::int64_t e = begin; e < end; ++e) {
    if (rows.band[e] <= band) continue;  // not selected at this threshold
    const double* w = weights + static_cast<std::size_t>(rows.frame[e]) * kRunLanes;
    const Batch cdf(rows.cdf[e]);
    for (std::size_t i = 0; i < kRunBatches; ++i) {
      const Batch before = c[i];
      c[i] = before + Batch::load_unaligned(w + i * kLanes);
      const Batch expected = nb[i] * cdf;
      top[i] = xsimd::max(top[i], xsimd::max(c[i] - expected, expected - before));
    }
  }
  StoreLanes(top, best);
}

void CoverageAreaOf(const double* counts, const double* levels, std::size_t num_levels, bool toolbox,
                    const double* n, double* area) {
  Batch cumulative[kRunBatches], previous[kRunBatches], sum[kRunBatches], nb[kRunBatches];
  LoadLanes(n, nb);
  for (std::size_t i = 0; i < kRunBatches; ++i) cumulative[i] = previous[i] = sum[i] = Batch(0.0);
  for (std::size_t q = 0; q < num_levels; ++q) {
    const double p = levels[q];
    // As MiscalibrationSegment: 0.5 h (|d0| + |d1|), or where the toolbox's
    // curve crosses the diagonal 0.5 h (d0^2 + d1^2) / (|d0| + |d1|).
    const Batch half_h(q > 0 ? 0.5 * (p - levels[q - 1]) : 0.0);
    for (std::size_t i = 0; i < kRunBatches; ++i) {
      cumulative[i] += Batch::load_unaligned(counts + q * kRunLanes + i * kLanes);
      const Batch offset = cumulative[i] - nb[i] * Batch(p);
      if (q > 0) {
        const Batch d0 = previous[i], d1 = offset;
        const Batch abs_sum = xsimd::abs(d0) + xsimd::abs(d1);
        Batch segment = half_h * abs_sum;
        if (toolbox) segment = xsimd::select(d0 * d1 >= Batch(0.0), segment, half_h * (d0 * d0 + d1 * d1) / abs_sum);
        sum[i] += segment;
      }
      previous[i] = offset;
    }
  }
  for (std::size_t i = 0; i < kRunBatches; ++i) (sum[i] / nb[i]).store_unaligned(area + i * kLanes);
}
