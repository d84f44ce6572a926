#include "calib/objectives/variance_objectives.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <numeric>
#include <optional>
#include <vector>

#include <tbb/parallel_for.h>

#include "calib/kernels/kernels.hpp"

namespace calib {

std::string_view VarianceLossName(VarianceLoss loss) {
  return loss == VarianceLoss::kMca ? "mca" : "gaussian-nll";
}

namespace {

kernels::VarianceColumns ColumnsOf(const VarianceSlice& s) {
  return {s.v.data(), s.ego_dist.data(), s.z.data(), s.residual.data(),
          static_cast<std::size_t>(s.size()), s.yaw};
}

// The float32 pass's margin: four times a bound of the relative error of its
// standardised residual against the double pass's, for the rows and
// parameters that FloatRowsInRange and FloatParamsInRange admit (docs/
// choices.md, "The MCA objective's float32 pass", has the derivation). u is
// float's unit roundoff; each input and parameter rounded to float is a u.
// w: TS's v / T has 3u. DA-TS: x = s_sigma z has 3u, which |x| sech^2(x) <=
// 0.45 turns into 1.35u of tanh; tanh's own error is at most 1.35u absolute
// over every float (xsimd 8.1, checked exhaustively against the double
// tanh: 1.3474u at 0.63172078, with fused polynomials on AVX2 and AVX-512,
// whose results are the same bits, and 1.3474u unfused; benchmarks/
// float_tanh_error.cpp), taken as 4u; phi = 1 + gamma tanh adds three
// roundings and is at least 1 - gamma; s v + b (all >= 0) has 5u; their product adds u.
// s = |r| / sqrt(w) by an inverse square root with one Newton step (8u, see
// the kernel's StandardisedF32): u for r, half of w's error, 8u, and two
// roundings (|r| sqrt(w) = |r| (w / sqrt(w)) of yaw's included): 11u + w/2.
float FloatPassMargin(RegMethod method, double gamma) {
  constexpr double u = 0x1p-24;
  constexpr double kTanhError = 4.0;
  double w = 3.0 * u;
  if (method == RegMethod::kDATS) {
    const double phi = (gamma * (kTanhError + 1.35 + 3.0) + 2.0) * u / (1.0 - gamma);
    w = 5.0 * u + phi + u;
  }
  const double relative = 11.0 * u + 0.5 * w;
  // The widening itself rounds twice in float: 2u more.
  return static_cast<float>(4.0 * relative + 2.0 * u);
}

// Rows the float32 pass may take: finite, v in [1e-30, 1e15], and z and the
// residual 0 or of magnitude in [1e-30, 1e15]. In that range nothing
// overflows in float for the parameters FloatParamsInRange admits, only the
// standardised residual can underflow (kFloatPassSlack covers it), and each
// rounding to float is a relative error of at most u.
bool FloatRowsInRange(const VarianceSlice& s) {
  const auto in_range = [](double x) {
    const double a = std::abs(x);
    return a == 0.0 || (a >= 1e-30 && a <= 1e15);
  };
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (!(s.v(i) >= 1e-30 && s.v(i) <= 1e15) || !in_range(s.z(i)) || !in_range(s.residual(i)))
      return false;
  }
  return true;
}

// Parameters the float32 pass may take: TS's T, DA-TS's s in [1e-6, 1e6],
// DA-TS's b in [0, 1e15] (so s v + b does not cancel) and |s_sigma| <= 1e6,
// with gamma in [0, 0.95]; the fit bounds lie inside.
bool FloatParamsInRange(RegMethod method, const double* p, double gamma) {
  const auto scale = [](double x) { return x >= 1e-6 && x <= 1e6; };
  if (method == RegMethod::kTS) return scale(p[0]);
  return scale(p[0]) && p[1] >= 0.0 && p[1] <= 1e15 && std::abs(p[2]) <= 1e6 && gamma >= 0.0 &&
         gamma <= 0.95;
}

// The bucket of a pair of cells (kernels::StandardisedCellPairsF32: index
// 2 c + g holds cells c to c + g, g in {0, 1}): their bucket when both are
// pure and the same, else kMixedCell. The NaN cell's pairs are never
// settled: a NaN from the float pass says nothing of the double pass.
std::vector<std::uint8_t> MakePairBuckets(const CoverageLevels& levels) {
  const std::size_t cells = static_cast<std::size_t>(CoverageLevels::kCells) + 2;
  const std::size_t nan_cell = cells - 1;
  std::vector<std::uint8_t> pairs(2 * cells, CoverageLevels::kMixedCell);
  for (std::size_t c = 0; c < nan_cell; ++c) {
    pairs[2 * c] = levels.cell_bucket[c];
    if (c + 1 < nan_cell && levels.cell_bucket[c] == levels.cell_bucket[c + 1])
      pairs[2 * c + 1] = levels.cell_bucket[c];
  }
  return pairs;
}

const std::vector<std::uint8_t>& PairBucketsOf(McaVariant variant) {
  static const std::vector<std::uint8_t> design = MakePairBuckets(LevelsOf(McaVariant::kDesign));
  static const std::vector<std::uint8_t> toolbox =
      MakePairBuckets(LevelsOf(McaVariant::kUncertaintyToolbox));
  return variant == McaVariant::kDesign ? design : toolbox;
}

// Coverage by level bucket: the SIMD pass standardises a block of residuals
// and finds each one's cell of the fine coverage table, then each goes to
// the first level whose interval holds it: the cell's bucket, or, in the
// one cell in about 480 that holds a level boundary, CoverageBucket's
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
  static constexpr std::size_t kMaxBuckets = 101;  // the most levels of a variant
  static constexpr std::size_t kWays = 4;           // histograms taking turns

 public:
  McaObjective(const VarianceSlice& s, double gamma, McaVariant variant, RegMethod method,
               int num_params, kernels::StandardisedResidualCells standardise,
               kernels::StandardisedCellPairsF32 float_pass, bool order_by_density)
      : ordered_(order_by_density && !InDensityOrder(s)
                     ? std::optional<VarianceSlice>(OrderedByDensity(s))
                     : std::nullopt),
        s_(ordered_ ? *ordered_ : s), gamma_(gamma), variant_(variant), levels_(LevelsOf(variant)),
        pair_buckets_(PairBucketsOf(variant)), method_(method), num_params_(num_params),
        standardise_(standardise) {
    assert(levels_.levels.size() <= kMaxBuckets);
    if (float_pass != nullptr && FloatRowsInRange(s_)) {
      float_pass_ = float_pass;
      float_margin_ = FloatPassMargin(method, gamma);
      v32_ = s_.v.cast<float>();
      z32_ = s_.z.cast<float>();
      residual32_ = s_.residual.cast<float>();
    }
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
    const bool in_float = float_pass_ != nullptr && FloatParamsInRange(method_, p, gamma_);
    constexpr std::size_t kChunk = 4096;
    const std::size_t chunks = (rows.n + kChunk - 1) / kChunk;
    if (chunks <= 1) {
      CountRows(rows, 0, rows.n, p, in_float, buckets.data());
    } else {
      std::vector<std::array<std::int64_t, kMaxBuckets>> counts(chunks);
      tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t c) {
        counts[c].fill(0);
        CountRows(rows, c * kChunk, std::min(rows.n, (c + 1) * kChunk), p, in_float,
                  counts[c].data());
      });
      for (const auto& chunk : counts)
        for (std::size_t k = 0; k < buckets.size(); ++k) buckets[k] += chunk[k];
    }
    return 100.0 * MiscalibrationAreaFromBuckets(buckets.data(), s_.size(), variant_);
  }

 private:
  // Four histograms of uint32 counts that take turns, so that consecutive
  // rows of one bucket do not wait on each other's increment; they are
  // integers, so their sum does not depend on the order. Flushed into the
  // int64 buckets long before they could wrap.
  struct Histograms {
    std::uint32_t counts[kWays][kMaxBuckets] = {};
    std::size_t counted = 0;
    std::int64_t* buckets;

    explicit Histograms(std::int64_t* out) : buckets(out) {}
    ~Histograms() { Flush(); }
    // count(i, way) for the rows i of a block of m, the ways in turn (the
    // increments written out: a loop over the ways was measured slower).
    template <class Count>
    void CountBlock(std::size_t m, const Count& count) {
      static_assert(kWays == 4);
      std::size_t i = 0;
      for (; i + kWays <= m; i += kWays) {
        count(i, counts[0]);
        count(i + 1, counts[1]);
        count(i + 2, counts[2]);
        count(i + 3, counts[3]);
      }
      for (; i < m; ++i) count(i, counts[0]);
      if ((counted += m) >= (std::size_t{1} << 30)) Flush();
    }
    void Flush() {
      for (std::size_t k = 0; k < kMaxBuckets; ++k) {
        for (auto& way : counts) buckets[k] += way[k];
        for (auto& way : counts) way[k] = 0;
      }
      counted = 0;
    }
  };

  // Adds the level buckets of rows [begin, end) to `buckets`.
  void CountRows(const kernels::VarianceColumns& rows, std::size_t begin, std::size_t end,
                 const double* p, bool in_float, std::int64_t* buckets) const {
    if (in_float) return CountRowsFromFloat(rows, begin, end, p, buckets);
    // A block small enough for the stack and the first-level cache.
    constexpr std::size_t kBlock = 1024;
    double standardised[kBlock];
    std::int64_t cells[kBlock];
    Histograms histograms(buckets);
    const std::uint8_t* cell_bucket = levels_.cell_bucket.data();
    for (std::size_t from = begin; from < end; from += kBlock) {
      const std::size_t to = std::min(end, from + kBlock);
      standardise_(rows, from, to, gamma_, p, standardised, CoverageLevels::kCellsPerUnit,
                   CoverageLevels::kCells, cells);
      histograms.CountBlock(to - from, [&](std::size_t i, std::uint32_t* way) {
        std::size_t b = cell_bucket[cells[i]];
        if (__builtin_expect(b == CoverageLevels::kMixedCell, 0))
          b = static_cast<std::size_t>(CoverageBucket(standardised[i], levels_));
        ++way[b];
      });
    }
  }

  // CountRows with the float32 pass first: a row whose interval's cells
  // share one bucket is counted there (the double pass's residual lies in
  // the interval, so it has that bucket); the others, about one in 260 on
  // the default data (those of the cells that hold a boundary, chiefly),
  // are gathered and settled by the double pass as CountRows settles them.
  // So every row gets the double pass's bucket, and the counts are the same.
  void CountRowsFromFloat(const kernels::VarianceColumns& rows, std::size_t begin,
                          std::size_t end, const double* p, std::int64_t* buckets) const {
    constexpr std::size_t kBlock = 1024;
    std::int32_t pairs[kBlock];
    std::uint32_t undecided[kBlock];
    Histograms histograms(buckets);
    const std::uint8_t* pair_bucket = pair_buckets_.data();
    const kernels::VarianceColumnsF32 rows32{v32_.data(), z32_.data(), residual32_.data(), rows.n,
                                             rows.yaw};
    for (std::size_t from = begin; from < end; from += kBlock) {
      const std::size_t to = std::min(end, from + kBlock);
      float_pass_(rows32, from, to, gamma_, p, float_margin_,
                  static_cast<float>(CoverageLevels::kCellsPerUnit),
                  static_cast<std::int32_t>(CoverageLevels::kCells), pairs, nullptr);
      std::size_t num_undecided = 0;
      histograms.CountBlock(to - from, [&](std::size_t i, std::uint32_t* way) {
        const std::size_t b = pair_bucket[pairs[i]];
        if (__builtin_expect(b == CoverageLevels::kMixedCell, 0))
          undecided[num_undecided++] = static_cast<std::uint32_t>(i);
        else
          ++way[b];
      });
      if (num_undecided > 0)
        SettleInDouble(rows, from, undecided, num_undecided, p, histograms.counts[0]);
    }
  }

  // The double pass over rows from + rows[0, n), gathered into contiguous
  // columns (a row's value does not depend on the rows that share its batch:
  // tests/test_kernels.cpp), each counted into `counts` by its bucket.
  void SettleInDouble(const kernels::VarianceColumns& all, std::size_t from,
                      const std::uint32_t* rows, std::size_t n, const double* p,
                      std::uint32_t* counts) const {
    constexpr std::size_t kGather = 128;
    double v[kGather], d[kGather], z[kGather], r[kGather], standardised[kGather];
    std::int64_t cells[kGather];
    for (std::size_t start = 0; start < n; start += kGather) {
      const std::size_t m = std::min(n, start + kGather) - start;
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t row = from + rows[start + k];
        v[k] = all.v[row];
        d[k] = all.ego_dist[row];
        z[k] = all.z[row];
        r[k] = all.residual[row];
      }
      const kernels::VarianceColumns gathered{v, d, z, r, m, all.yaw};
      standardise_(gathered, 0, m, gamma_, p, standardised, CoverageLevels::kCellsPerUnit,
                   CoverageLevels::kCells, cells);
      for (std::size_t k = 0; k < m; ++k)
        ++counts[CoverageBucketInCell(standardised[k], cells[k], levels_)];
    }
  }

  // Whether the slice's rows are in order of |z| already (a fit's slices
  // are: fit_regression.cpp sorts each group's rows once for its outputs).
  static bool InDensityOrder(const VarianceSlice& s) {
    for (Eigen::Index i = 1; i < s.size(); ++i)
      if (std::abs(s.z(i)) < std::abs(s.z(i - 1))) return false;
    return true;
  }

  // The slice's rows in DensityOrder.
  static VarianceSlice OrderedByDensity(const VarianceSlice& s) {
    const std::vector<Eigen::Index> order = DensityOrder(s.z.data(), s.size());
    VarianceSlice out;
    out.yaw = s.yaw;
    out.v = s.v(order);
    out.ego_dist = s.ego_dist(order);
    out.z = s.z(order);
    out.residual = s.residual(order);
    return out;
  }

  // The slice in order of |z| for a density-aware map whose slice is not in
  // that order (s_ refers to it), else none (s_ is the caller's slice, which
  // outlives the objective).
  const std::optional<VarianceSlice> ordered_;
  const VarianceSlice& s_;
  double gamma_;
  McaVariant variant_;
  const CoverageLevels& levels_;
  const std::vector<std::uint8_t>& pair_buckets_;
  RegMethod method_;
  int num_params_;
  kernels::StandardisedResidualCells standardise_;
  // The float32 pass and its rows, when the map has one and every row is in
  // its range (FloatRowsInRange); else null and empty.
  kernels::StandardisedCellPairsF32 float_pass_ = nullptr;
  float float_margin_ = 0.0f;
  Eigen::VectorXf v32_, z32_, residual32_;
};

// The mean Gaussian NLL by the SIMD pass, with analytic gradients.
class GaussianNllObjective final : public Objective {
 public:
  GaussianNllObjective(const VarianceSlice& s, double gamma, int num_params,
                       kernels::VarianceNllSum sum, kernels::VarianceNllSumWithHessian with_hessian)
      : s_(s), gamma_(gamma), num_params_(num_params), sum_(sum), with_hessian_(with_hessian) {}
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

  bool HasHessian() const override { return true; }

  double ValueGradientHessian(const double* p, double* gradient, double* hessian) const override {
    double packed[maps::kMaxParameters * (maps::kMaxParameters + 1) / 2];
    const double value = with_hessian_(ColumnsOf(s_), gamma_, p, gradient, packed);
    UnpackMeanHessian(num_params_, packed, Count(), gradient, hessian);
    return value / Count();
  }

 private:
  double Count() const { return static_cast<double>(s_.size()); }
  const VarianceSlice& s_;
  double gamma_;
  int num_params_;
  kernels::VarianceNllSum sum_;
  kernels::VarianceNllSumWithHessian with_hessian_;
};

}  // namespace

std::vector<Eigen::Index> DensityOrder(const double* z, Eigen::Index n) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(),
                   [z](Eigen::Index a, Eigen::Index b) { return std::abs(z[a]) < std::abs(z[b]); });
  return order;
}

float McaFloatPassMargin(RegMethod method, double gamma) { return FloatPassMargin(method, gamma); }

bool McaFloatPassTakesRows(RegMethod method, const VarianceSlice& slice) {
  return kernels::ActiveKernels().standardised_cell_pairs_f32[static_cast<std::size_t>(method)] !=
             nullptr &&
         FloatRowsInRange(slice);
}

bool McaFloatPassTakesParams(RegMethod method, const double* params, double gamma) {
  return FloatParamsInRange(method, params, gamma);
}

std::unique_ptr<Objective> MakeVarianceObjective(RegMethod method, VarianceLoss loss,
                                                 const VarianceSlice& slice, double gamma,
                                                 McaVariant variant) {
  const kernels::KernelTable& table = kernels::ActiveKernels();
  const auto index = static_cast<std::size_t>(method);
  const int num_params = maps::TraitsOf(method).num_params;
  if (loss == VarianceLoss::kMca) {
    return std::make_unique<McaObjective>(slice, gamma, variant, method, num_params,
                                          table.standardised_residual_cells[index],
                                          table.standardised_cell_pairs_f32[index],
                                          maps::TraitsOf(method).density_aware);
  }
  return std::make_unique<GaussianNllObjective>(slice, gamma, num_params, table.gaussian_nll[index],
                                                table.gaussian_nll_hessian[index]);
}

}  // namespace calib
