#include "calib/bootstrap.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "bootstrap_statistics.hpp"
#include "calib/error.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/metrics.hpp"

namespace calib {

bool BootstrapOptions::IsValid(std::string* error) const {
  if (replicates < 1) {
    *error = "the number of resamples must be >= 1";
    return false;
  }
  if (!(confidence > 0.0 && confidence < 1.0)) {
    *error = "the confidence must lie in (0, 1)";
    return false;
  }
  return true;
}

ReplicateFigures::ReplicateFigures(int replicates, size_t thresholds)
    : replicates_(replicates),
      thresholds_(thresholds),
      per_threshold_(static_cast<size_t>(replicates) * thresholds * kNumMetrics,
                     std::numeric_limits<double>::quiet_NaN()),
      headline_(static_cast<size_t>(replicates) * kNumMetrics, std::numeric_limits<double>::quiet_NaN()) {}

void ReplicateFigures::TakeFamily(const ReplicateFigures& from, bool classification) {
  if (from.replicates_ != replicates_ || from.thresholds_ != thresholds_)
    throw Error(ErrorCode::kOther, "ReplicateFigures::TakeFamily: the figures are of other resamples or grids");
  const int first = classification ? 0 : kNumClassificationMetrics;
  const int last = classification ? kNumClassificationMetrics : kNumMetrics;
  for (int r = 0; r < replicates_; ++r)
    for (size_t t = 0; t < thresholds_; ++t)
      for (int m = first; m < last; ++m) PerThreshold(r, t, m) = from.PerThreshold(r, t, m);
}

void ReplicateFigures::Summarise() {
  for (int r = 0; r < replicates_; ++r) {
    for (int m = 0; m < kNumMetrics; ++m) {
      double sum = 0.0;
      int count = 0;
      for (size_t t = 0; t < thresholds_; ++t) {
        const double v = PerThreshold(r, t, m);
        if (!std::isnan(v)) {
          sum += v;
          ++count;
        }
      }
      headline_[static_cast<size_t>(r) * kNumMetrics + static_cast<size_t>(m)] =
          count == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / count;
    }
  }
}

namespace {

using bootstrap_detail::CellRuns;
using bootstrap_detail::ClassStatistics;
using bootstrap_detail::GroupStatistics;

// Resamples summed at once: one cache line of weights a frame.
constexpr int kLanes = static_cast<int>(kernels::kRunLanes);

// A block's frame weights, frame by frame: as doubles, and as floats where
// every count sum of the block stays below 2^24 (then exact: the same
// numbers from half the bytes), else null.
struct BlockWeights {
  const double* value = nullptr;
  const float* count = nullptr;
};

// out[(cell * width + v) * kLanes + j] (width 0: one value) = the sum over
// the cell's entries of value v times the entry's frame weight in lane j,
// on the CPU's SIMD instruction set (the same bits on every one).
void SumRuns(const CellRuns& runs, const BlockWeights& w, std::vector<double>* out) {
  const double* weights = w.value;
  if (runs.width == 0 && w.count != nullptr) {
    out->resize(static_cast<size_t>(runs.cells()) * kLanes);
    kernels::ActiveKernels().weight_counts_f32(
        kernels::WeightedRuns{runs.start.data(), runs.cells(), runs.frame.data(), nullptr, 0}, w.count, out->data());
    return;
  }
  const kernels::WeightedRunSums sums =
      runs.width <= kernels::kMaxRunWidth ? kernels::ActiveKernels().weighted_run_sums[static_cast<size_t>(runs.width)]
                                          : nullptr;
  if (sums == nullptr) throw Error(ErrorCode::kOther, "bootstrap: a table of an unexpected width");
  out->resize(static_cast<size_t>(runs.cells()) * static_cast<size_t>(std::max(runs.width, 1)) * kLanes);
  sums(kernels::WeightedRuns{runs.start.data(), runs.cells(), runs.frame.data(), runs.value.data(), runs.width},
       weights, out->data());
}

// Sums of bands b..bands-1 in place of band b's: threshold b of the group
// takes the rows of bands b + 1 and above (band 1 is the lowest threshold's
// own), `stride` values a band.
void CumulateBands(int bands, size_t stride, std::vector<double>* sums) {
  for (int b = bands - 2; b >= 0; --b) {
    double* here = sums->data() + static_cast<size_t>(b) * stride;
    const double* above = here + stride;
    for (size_t k = 0; k < stride; ++k) here[k] += above[k];
  }
}

// A block's class sums: [(lane * bands + b) * kNumMetrics + m], and how
// many classes they add.
struct BlockSums {
  std::vector<double> sum;
  std::vector<int> count;
  int bands = 0;
  size_t At(int lane, int b, int m) const {
    return (static_cast<size_t>(lane) * static_cast<size_t>(bands) + static_cast<size_t>(b)) * kNumMetrics +
           static_cast<size_t>(m);
  }
  void Add(int lane, int b, int m, double v) {
    sum[At(lane, b, m)] += v;
    ++count[At(lane, b, m)];
  }
};

// Buffers a block reuses from class to class.
struct Scratch {
  std::vector<double> bins, totals, coverage, ks_count, ks_per_band, ks_n, ks_sup, ks_bound;
  std::vector<std::uint8_t> ks_walked;
};

void ClassificationFigures(const ClassStatistics& s, const BlockWeights& weights, const EvaluationOptions& options,
                           int bands, Scratch* scratch, BlockSums* out) {
  const int num_bins = options.classification.bins;
  SumRuns(s.bins, weights, &scratch->bins);
  SumRuns(s.totals, weights, &scratch->totals);
  CumulateBands(bands, static_cast<size_t>(num_bins) * 2 * kLanes, &scratch->bins);
  CumulateBands(bands, 4 * kLanes, &scratch->totals);
  for (int b = 0; b < bands; ++b) {
    const double* totals = scratch->totals.data() + static_cast<size_t>(b) * 4 * kLanes;
    const double* bins = scratch->bins.data() + static_cast<size_t>(b) * static_cast<size_t>(num_bins) * 2 * kLanes;
    for (int j = 0; j < kLanes; ++j) {
      const double n = totals[j];
      if (n == 0.0) continue;  // the class is absent from this resample at this threshold
      double dece = 0.0, laece = 0.0;
      for (int bin = 0; bin < num_bins; ++bin) {
        dece += std::abs(bins[(static_cast<size_t>(bin) * 2) * kLanes + static_cast<size_t>(j)]);
        laece += std::abs(bins[(static_cast<size_t>(bin) * 2 + 1) * kLanes + static_cast<size_t>(j)]);
      }
      out->Add(j, b, int(Metric::kDece), 100.0 * (dece / n));
      out->Add(j, b, int(Metric::kLaece), 100.0 * (laece / n));
      out->Add(j, b, int(Metric::kLaace), 100.0 * (totals[kLanes + j] / n));
      out->Add(j, b, int(Metric::kNll), totals[2 * kLanes + j] / n);
      out->Add(j, b, int(Metric::kBrier), totals[3 * kLanes + j] / n);
    }
  }
}

// The KS statistic of every lane and band, n sup |F_n - F| with F_n
// weighted (n the band's weighted true positives, out in `n`), exactly as a
// walk over the true positives in M^2 order computes it: after a selected
// row of weight w the band's count is C, and the row bounds the supremum by
// C - n F and n F - (C - w). The counts are integers, so summing a block's
// weights first gives the walk's counts at the block's ends exactly; a
// block's rows reach at most C(end) - n F(first) and n F(last) - C(start)
// (rounding is monotone: in floating point too), and the blocks' end rows'
// own terms bound the supremum from below (a term of a row a band leaves
// out never exceeds a selected row's), so only the blocks whose bound
// passes the supremum so far are walked row by row: first each lane's block
// of the largest bound (it usually holds the supremum), then the rest.
class KsWalk {
 public:
  KsWalk(const ClassStatistics& s, const BlockWeights& weights, int bands)
      : s_(s), weights_(weights), bands_(bands), kernels_(kernels::ActiveKernels()) {}

  void Run(Scratch* scratch, std::vector<double>* n, std::vector<double>* sup) {
    const auto rows = static_cast<std::int64_t>(s_.ks_frame.size());
    blocks_ = (rows + s_.ks_block - 1) / s_.ks_block;
    SumBlocks(&scratch->ks_count, &scratch->ks_per_band);
    const double* count = scratch->ks_count.data();
    n->assign(count + At(blocks_, 0), count + At(blocks_, 0) + static_cast<size_t>(bands_) * kLanes);
    sup->assign(static_cast<size_t>(bands_) * kLanes, 0.0);
    std::vector<double>& bound = scratch->ks_bound;
    bound.resize(static_cast<size_t>(blocks_) * kLanes);
    std::vector<std::uint8_t>& walked = scratch->ks_walked;
    const kernels::KsRows order{s_.ks_frame.data(), s_.ks_band.data(), s_.ks_cdf.data()};
    for (int b = 0; b < bands_; ++b) {
      double* best = sup->data() + static_cast<size_t>(b) * kLanes;
      const double* nb = n->data() + static_cast<size_t>(b) * kLanes;
      kernels_.ks_bounds(count + At(0, b), static_cast<size_t>(bands_) * kLanes, blocks_, s_.ks_first_cdf.data(),
                         s_.ks_last_cdf.data(), nb, best, bound.data());
      const auto walk = [&](std::int64_t k) {
        walked[static_cast<size_t>(k)] = 1;
        kernels_.ks_walk(order, k * s_.ks_block, std::min(rows, (k + 1) * s_.ks_block), b, weights_.value,
                         count + At(k, b), nb, best);
      };
      walked.assign(static_cast<size_t>(blocks_), 0);
      for (int j = 0; j < kLanes; ++j) {
        std::int64_t top = 0;
        for (std::int64_t k = 1; k < blocks_; ++k)
          if (bound[static_cast<size_t>(k * kLanes + j)] > bound[static_cast<size_t>(top * kLanes + j)]) top = k;
        if (walked[static_cast<size_t>(top)] == 0 && Reaches(bound.data() + top * kLanes, best)) walk(top);
      }
      for (std::int64_t k = 0; k < blocks_; ++k)
        if (walked[static_cast<size_t>(k)] == 0 && Reaches(bound.data() + k * kLanes, best)) walk(k);
    }
  }

 private:
  size_t At(std::int64_t block, int band) const {
    return (static_cast<size_t>(block) * static_cast<size_t>(bands_) + static_cast<size_t>(band)) * kLanes;
  }

  // count[At(k, b)]: band b's weighted rows before block k (k = blocks_: all).
  void SumBlocks(std::vector<double>* count, std::vector<double>* per_band_sums) const {
    SumRuns(s_.ks_blocks, weights_, per_band_sums);
    count->resize(At(blocks_ + 1, 0));
    std::fill(count->begin(), count->begin() + static_cast<std::ptrdiff_t>(At(1, 0)), 0.0);
    for (std::int64_t k = 0; k < blocks_; ++k) {
      // A row of band r is selected by the thresholds below r.
      const double* per_band = per_band_sums->data() + At(k, 0);
      double* next = count->data() + At(k + 1, 0);
      const double* here = count->data() + At(k, 0);
      double above[kLanes] = {};
      for (int b = bands_ - 1; b >= 0; --b) {
        for (int j = 0; j < kLanes; ++j) {
          above[j] += per_band[static_cast<size_t>(b) * kLanes + static_cast<size_t>(j)];
          next[static_cast<size_t>(b) * kLanes + static_cast<size_t>(j)] =
              here[static_cast<size_t>(b) * kLanes + static_cast<size_t>(j)] + above[j];
        }
      }
    }
  }

  static bool Reaches(const double* bound, const double* best) {
    bool reaches = false;
    for (int j = 0; j < kLanes; ++j) reaches |= bound[j] > best[j];
    return reaches;
  }

  const ClassStatistics& s_;
  BlockWeights weights_;
  int bands_;
  const kernels::KernelTable& kernels_;
  std::int64_t blocks_ = 0;
};

void RegressionFigures(const ClassStatistics& s, const BlockWeights& weights, const EvaluationOptions& options,
                       int bands, Scratch* scratch, BlockSums* out) {
  if (s.ks_frame.empty()) return;  // no true positive
  std::vector<double>& n = scratch->ks_n;
  std::vector<double>& sup = scratch->ks_sup;
  KsWalk(s, weights, bands).Run(scratch, &n, &sup);
  SumRuns(s.coverage, weights, &scratch->coverage);
  const CoverageLevels& levels = LevelsOf(options.mca_variant);
  const size_t per_output = levels.levels.size() * kLanes;
  CumulateBands(bands, kBoxDims * per_output, &scratch->coverage);
  for (int b = 0; b < bands; ++b) {
    const double* nb = n.data() + static_cast<size_t>(b) * kLanes;
    std::array<std::array<double, kLanes>, kBoxDims> mca;
    for (int k = 0; k < kBoxDims; ++k) {
      kernels::ActiveKernels().coverage_area(
          scratch->coverage.data() + (static_cast<size_t>(b) * kBoxDims + k) * per_output, levels.levels.data(),
          levels.levels.size(), options.mca_variant == McaVariant::kUncertaintyToolbox, nb,
          mca[static_cast<size_t>(k)].data());
    }
    for (int j = 0; j < kLanes; ++j) {
      if (nb[j] == 0.0) continue;  // no true positive of the class in this resample at this threshold
      const auto at = [&](int k) { return 100.0 * mca[static_cast<size_t>(k)][static_cast<size_t>(j)]; };
      out->Add(j, b, int(Metric::kMcaXyz), (at(0) + at(1) + at(2)) / 3.0);
      out->Add(j, b, int(Metric::kMcaLwh), (at(3) + at(4) + at(5)) / 3.0);
      out->Add(j, b, int(Metric::kMcaYaw), at(6));
      out->Add(j, b, int(Metric::kKsXyz), 100.0 * (sup[static_cast<size_t>(b) * kLanes + j] / nb[j]));
    }
  }
}

// The most entries of a cell of the width-0 tables (coverage, KS blocks).
std::int64_t LongestCountRun(const GroupStatistics& g) {
  std::int64_t longest = 0;
  for (const ClassStatistics& s : g.classes)
    for (const CellRuns* runs : {&s.coverage, &s.ks_blocks})
      for (size_t c = 0; c + 1 < runs->start.size(); ++c)
        longest = std::max(longest, runs->start[c + 1] - runs->start[c]);
  return longest;
}

// Every resample's figures at the group's thresholds (grid positions
// `positions`, ascending threshold), into `out`: the families the group
// computes, class-averaged.
void ReplicateGroup(const GroupStatistics& g, const Resamples& resamples, const std::vector<size_t>& positions,
                    const EvaluationOptions& options, ReplicateFigures* out) {
  const int replicates = resamples.replicates();
  const int blocks = (replicates + kLanes - 1) / kLanes;
  const int first_metric = options.classification_metrics ? 0 : kNumClassificationMetrics;
  const int last_metric = options.regression_metrics ? kNumMetrics : kNumClassificationMetrics;
  // A count sum is at most a cell's entries times the largest weight.
  const bool float_counts = LongestCountRun(g) * resamples.MaxCount() < (std::int64_t{1} << 24);
  // A thread's buffers serve its blocks one after the other (scratch only:
  // no value carries from one block to the next).
  struct Buffers {
    std::vector<double> weights;
    std::vector<float> counts;
    BlockSums sums;
    Scratch scratch;
  };
  tbb::enumerable_thread_specific<Buffers> buffers;
  tbb::parallel_for(tbb::blocked_range<int>(0, blocks), [&](const tbb::blocked_range<int>& range) {
    Buffers& local = buffers.local();
    std::vector<double>& weights = local.weights;
    weights.resize(static_cast<size_t>(resamples.num_frames()) * kLanes);
    if (float_counts) local.counts.resize(weights.size());
    const BlockWeights block_weights{weights.data(), float_counts ? local.counts.data() : nullptr};
    BlockSums& sums = local.sums;
    sums.bands = g.bands;
    Scratch& scratch = local.scratch;
    for (int block = range.begin(); block < range.end(); ++block) {
      const int first = block * kLanes, count = std::min(kLanes, replicates - first);
      resamples.Weights(first, count, kLanes, weights.data());
      if (float_counts) resamples.Weights(first, count, kLanes, local.counts.data());
      sums.sum.assign(static_cast<size_t>(kLanes) * static_cast<size_t>(g.bands) * kNumMetrics, 0.0);
      sums.count.assign(sums.sum.size(), 0);
      for (const ClassStatistics& s : g.classes) {
        if (g.classification) ClassificationFigures(s, block_weights, options, g.bands, &scratch, &sums);
        if (g.regression) RegressionFigures(s, block_weights, options, g.bands, &scratch, &sums);
      }
      for (int j = 0; j < count; ++j) {
        for (int b = 0; b < g.bands; ++b) {
          for (int m = first_metric; m < last_metric; ++m) {
            const size_t at = sums.At(j, b, m);
            out->PerThreshold(first + j, positions[static_cast<size_t>(b)], m) =
                sums.count[at] == 0 ? std::numeric_limits<double>::quiet_NaN() : sums.sum[at] / sums.count[at];
          }
        }
      }
    }
  });
}

void CheckShapes(const EvaluationInput& input, const FrameIndex& frames, const Resamples& resamples,
                 const std::vector<double>& thresholds, const ReplicateFigures& out) {
  if (static_cast<Eigen::Index>(frames.of_row.size()) != input.selection_score.size() ||
      frames.size() != resamples.num_frames() || out.replicates() != resamples.replicates() ||
      out.thresholds() != thresholds.size()) {
    throw Error(ErrorCode::kOther, "bootstrap: the input, frames, resamples and figures do not agree");
  }
}

}  // namespace

ReplicateFigures BootstrapEvaluate(const EvaluationInput& input, const FrameIndex& frames,
                                   const Resamples& resamples, const std::vector<double>& thresholds,
                                   const EvaluationOptions& options) {
  ReplicateFigures out(resamples.replicates(), thresholds.size());
  CheckShapes(input, frames, resamples, thresholds, out);
  std::vector<size_t> positions(thresholds.size());
  std::iota(positions.begin(), positions.end(), size_t{0});
  std::stable_sort(positions.begin(), positions.end(),
                   [&](size_t a, size_t b) { return thresholds[a] < thresholds[b]; });
  std::vector<double> ascending;
  for (size_t p : positions) ascending.push_back(thresholds[p]);
  if (!ascending.empty()) {
    const GroupStatistics g =
        bootstrap_detail::BuildGroupStatistics(input, frames, ascending, options, EvaluationOverrides{});
    ReplicateGroup(g, resamples, positions, options, &out);
  }
  out.Summarise();
  return out;
}

void BootstrapThreshold(const EvaluationInput& input, const FrameIndex& frames, const Resamples& resamples,
                        const std::vector<double>& thresholds, size_t t, const EvaluationOptions& options,
                        const EvaluationOverrides& overrides, ReplicateFigures* out) {
  CheckShapes(input, frames, resamples, thresholds, *out);
  const GroupStatistics g =
      bootstrap_detail::BuildGroupStatistics(input, frames, {thresholds[t]}, options, overrides);
  ReplicateGroup(g, resamples, {t}, options, out);
}

}  // namespace calib
