#include "calib/objectives/variance_objectives.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <numeric>
#include <optional>
#include <vector>

#include <tbb/parallel_for.h>

#include "calib/objectives/kernels.hpp"

namespace calib {

std::string_view VarianceLossName(VarianceLoss loss) {
  return loss == VarianceLoss::kMca ? "mca" : "gaussian-nll";
}

namespace {

kernels::VarianceColumns ColumnsOf(const VarianceSlice& s) {
  return {s.v.data(), s.ego_dist.data(), s.z.data(), s.residual.data(),
          static_cast<std::size_t>(s.size()), s.yaw};
}

// Coverage by level bucket: the SIMD pass standardises a block of residuals
// and finds each one's cell of the fine coverage table, then each goes to
// the first level whose interval holds it: the cell's bucket, or, in the
// one cell in about 120 that holds a level boundary, CoverageBucket's
// comparisons with the exact half-widths (CoverageBucketInCell). Measured on
// 36,000 rows (benchmarks/bench_fits.cpp): a binary search over squared
// half-widths took 3.06 ms, a guess from the error function 2.02 ms, the
// coarse table with a comparison per row 0.91 ms with scalar arithmetic;
// docs/benchmarks.md has the figures of the fine table.
//
// A density-aware map's tanh (xsimd's) takes a polynomial below |x| = 0.625
// and an exp above, and computes both for a batch that holds both. The
// objective therefore keeps its rows in order of |z|: for any s_sigma the
// argument s_sigma z then grows along the rows, so at most one batch holds
// both kinds and the others compute one (DA-TS 1.39 -> 0.94 ns a row in
// the map's pass on the default data's rows). Each row's value is the same
// in any batch, and the counts do not depend on the rows' order, so the
// objective's bits are those of the slice's own order.
class McaObjective final : public Objective {
 public:
  McaObjective(const VarianceSlice& s, double gamma, McaVariant variant, int num_params,
               kernels::StandardisedResidualCells standardise, bool order_by_density)
      : ordered_(order_by_density ? std::optional<VarianceSlice>(OrderedByDensity(s)) : std::nullopt),
        s_(ordered_ ? *ordered_ : s), gamma_(gamma), variant_(variant), levels_(LevelsOf(variant)),
        num_params_(num_params), standardise_(standardise) {
    assert(levels_.levels.size() <= kMaxBuckets);
  }
  int dimension() const override { return num_params_; }
  std::string name() const override { return "mca"; }

  // Rows in chunks of kChunk, counted in parallel when there are several:
  // the counts are integers, so their sum is the same whatever the split
  // and the threads (the bits of the objective do not depend on them). A
  // fit running alone, as the last of a job's fits often does, then uses
  // every thread of its arena; when all are busy, the chunks run one after
  // the other on the fit's own thread.
  double Value(const double* p) const override {
    std::array<std::int64_t, kMaxBuckets> buckets{};
    const kernels::VarianceColumns rows = ColumnsOf(s_);
    constexpr std::size_t kChunk = 4096;
    const std::size_t chunks = (rows.n + kChunk - 1) / kChunk;
    if (chunks <= 1) {
      CountRows(rows, 0, rows.n, p, buckets.data());
    } else {
      std::vector<std::array<std::int64_t, kMaxBuckets>> counts(chunks);
      tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
        counts[c].fill(0);
        CountRows(rows, c * kChunk, std::min(rows.n, (c + 1) * kChunk), p, counts[c].data());
      });
      for (const auto& chunk : counts)
        for (std::size_t k = 0; k < buckets.size(); ++k) buckets[k] += chunk[k];
    }
    return 100.0 * MiscalibrationAreaFromBuckets(buckets.data(), s_.size(), variant_);
  }

 private:
  // Adds the level buckets of rows [begin, end) to `buckets`. Four
  // histograms take turns so that consecutive rows of one bucket do not wait
  // on each other's increment; they are integers, so their sum does not
  // depend on the order.
  void CountRows(const kernels::VarianceColumns& rows, std::size_t begin, std::size_t end,
                 const double* p, std::int64_t* buckets) const {
    // A block small enough for the stack and the first-level cache.
    constexpr std::size_t kBlock = 1024;
    double standardised[kBlock];
    std::int64_t cells[kBlock];
    constexpr std::size_t kWays = 4;
    std::uint32_t counts[kWays][kMaxBuckets] = {};
    const std::uint8_t* cell_bucket = levels_.cell_bucket.data();
    std::size_t counted = 0;
    const auto flush = [&] {
      for (std::size_t k = 0; k < kMaxBuckets; ++k) {
        for (auto& way : counts) buckets[k] += way[k];
        for (auto& way : counts) way[k] = 0;
      }
      counted = 0;
    };
    for (std::size_t from = begin; from < end; from += kBlock) {
      const std::size_t to = std::min(end, from + kBlock);
      const std::size_t m = to - from;
      standardise_(rows, from, to, gamma_, p, standardised, CoverageLevels::kCellsPerUnit,
                   CoverageLevels::kCells, cells);
      const auto count = [&](std::size_t i, std::uint32_t* way) {
        std::size_t b = cell_bucket[cells[i]];
        if (__builtin_expect(b == CoverageLevels::kMixedCell, 0))
          b = static_cast<std::size_t>(CoverageBucket(standardised[i], levels_));
        ++way[b];
      };
      static_assert(kWays == 4);
      std::size_t i = 0;
      for (; i + kWays <= m; i += kWays) {
        count(i, counts[0]);
        count(i + 1, counts[1]);
        count(i + 2, counts[2]);
        count(i + 3, counts[3]);
      }
      for (; i < m; ++i) count(i, counts[0]);
      // uint32 counts: flushed long before they could wrap.
      if ((counted += m) >= (std::size_t{1} << 30)) flush();
    }
    flush();
  }

  // The slice's rows in order of |z| (ties in their own order).
  static VarianceSlice OrderedByDensity(const VarianceSlice& s) {
    std::vector<Eigen::Index> order(static_cast<std::size_t>(s.size()));
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    std::stable_sort(order.begin(), order.end(), [&s](Eigen::Index a, Eigen::Index b) {
      return std::abs(s.z(a)) < std::abs(s.z(b));
    });
    VarianceSlice out;
    out.yaw = s.yaw;
    out.v = s.v(order);
    out.ego_dist = s.ego_dist(order);
    out.z = s.z(order);
    out.residual = s.residual(order);
    return out;
  }

  static constexpr std::size_t kMaxBuckets = 101;  // the most levels of a variant
  // The slice in order of |z| for a density-aware map (s_ refers to it),
  // else none (s_ is the caller's slice, which outlives the objective).
  const std::optional<VarianceSlice> ordered_;
  const VarianceSlice& s_;
  double gamma_;
  McaVariant variant_;
  const CoverageLevels& levels_;
  int num_params_;
  kernels::StandardisedResidualCells standardise_;
};

// The mean Gaussian NLL by the SIMD pass, with analytic gradients.
class GaussianNllObjective final : public Objective {
 public:
  GaussianNllObjective(const VarianceSlice& s, double gamma, int num_params,
                       kernels::VarianceNllSum sum)
      : s_(s), gamma_(gamma), num_params_(num_params), sum_(sum) {}
  int dimension() const override { return num_params_; }
  std::string name() const override { return "gaussian-nll"; }
  double Value(const double* p) const override {
    return sum_(ColumnsOf(s_), gamma_, p, nullptr) / Count();
  }
  bool HasGradient() const override { return true; }

  double ValueAndGradient(const double* p, double* gradient) const override {
    const double value = sum_(ColumnsOf(s_), gamma_, p, gradient);
    for (int j = 0; j < num_params_; ++j) gradient[j] /= Count();
    return value / Count();
  }

 private:
  double Count() const { return static_cast<double>(s_.size()); }
  const VarianceSlice& s_;
  double gamma_;
  int num_params_;
  kernels::VarianceNllSum sum_;
};

}  // namespace

std::unique_ptr<Objective> MakeVarianceObjective(RegMethod method, VarianceLoss loss,
                                                 const VarianceSlice& slice, double gamma,
                                                 McaVariant variant) {
  const kernels::KernelTable& table = kernels::ActiveKernels();
  const auto index = static_cast<std::size_t>(method);
  const int num_params = maps::TraitsOf(method).num_params;
  if (loss == VarianceLoss::kMca) {
    return std::make_unique<McaObjective>(slice, gamma, variant, num_params,
                                          table.standardised_residual_cells[index],
                                          maps::TraitsOf(method).density_aware);
  }
  return std::make_unique<GaussianNllObjective>(slice, gamma, num_params, table.gaussian_nll[index]);
}

}  // namespace calib
