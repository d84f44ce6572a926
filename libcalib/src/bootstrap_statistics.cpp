#include "bootstrap_statistics.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/metrics.hpp"

namespace calib::bootstrap_detail {
namespace {

// Collects (cell, frame, sums) entries in frame order, then lays them out
// cell by cell (a stable counting sort keeps the frames ascending within a
// cell). For a width above 0, a frame's entries of one cell are added up as
// they come (in that order): the rows come frame by frame, so the frame's
// earlier entry of the cell is the cell's last one.
class CellRunsBuilder {
 public:
  // `expected`: about how many entries will come (reserved).
  CellRunsBuilder(std::int64_t cells, int width, size_t expected)
      : cells_(cells), width_(width), last_(width > 0 ? static_cast<size_t>(cells) : 0, -1) {
    cell_.reserve(expected);
    frame_.reserve(expected);
    value_.reserve(expected * static_cast<size_t>(width));
  }

  // An entry with its `width` values.
  template <size_t Width>
  void Add(std::int64_t cell, std::int32_t frame, const std::array<double, Width>& values) {
    std::int64_t& last = last_[static_cast<size_t>(cell)];
    if (last >= 0 && frame_[static_cast<size_t>(last)] == frame) {
      double* sums = value_.data() + static_cast<size_t>(last) * Width;
      for (size_t v = 0; v < Width; ++v) sums[v] += values[v];
      return;
    }
    last = static_cast<std::int64_t>(cell_.size());
    AddCount(cell, frame);
    for (double v : values) value_.push_back(v);
  }
  // An entry of a table of width 0.
  void AddCount(std::int64_t cell, std::int32_t frame) {
    cell_.push_back(cell);
    frame_.push_back(frame);
  }

  CellRuns Finish() {
    const size_t n = cell_.size(), width = static_cast<size_t>(width_);
    CellRuns out;
    out.width = width_;
    out.start.assign(static_cast<size_t>(cells_) + 1, 0);
    for (std::int64_t c : cell_) ++out.start[static_cast<size_t>(c) + 1];
    for (size_t c = 1; c < out.start.size(); ++c) out.start[c] += out.start[c - 1];
    // Each entry straight to its place.
    out.frame.resize(n);
    out.value.resize(n * width);
    std::vector<std::int64_t> next(out.start.begin(), out.start.end() - 1);
    for (size_t e = 0; e < n; ++e) {
      const auto at = static_cast<size_t>(next[static_cast<size_t>(cell_[e])]++);
      out.frame[at] = frame_[e];
      for (size_t v = 0; v < width; ++v) out.value[at * width + v] = value_[e * width + v];
    }
    std::vector<std::int64_t>().swap(cell_);
    std::vector<std::int32_t>().swap(frame_);
    std::vector<double>().swap(value_);
    return out;
  }

 private:
  std::int64_t cells_;
  int width_;
  std::vector<std::int64_t> last_;  // each cell's last entry (width > 0), -1 for none
  std::vector<std::int64_t> cell_;
  std::vector<std::int32_t> frame_;
  std::vector<double> value_;
};

// What one group's rows are measured with.
struct Sources {
  const Eigen::ArrayXd* confidence = nullptr;
  const BoxArray* var = nullptr;                // indexed by position
  const BoxArray* true_positive_var = nullptr;  // indexed by true-positive rank
  std::vector<std::int64_t> tp_rank;            // position -> rank, with true_positive_var
};

Sources SourcesOf(const EvaluationInput& in, const EvaluationOverrides& overrides,
                  const std::vector<std::int32_t>& band) {
  Sources s;
  s.confidence = overrides.confidence ? overrides.confidence
                 : in.confidence.size() == 0 ? &in.selection_score
                                             : &in.confidence;
  s.var = overrides.var;
  s.true_positive_var = overrides.true_positive_var;
  if (s.true_positive_var != nullptr) {
    // The i-th true positive the group's threshold selects, in input order,
    // is row i of the artefact's variances (EvaluationOverrides).
    s.tp_rank.assign(band.size(), -1);
    std::int64_t rank = 0;
    for (size_t j = 0; j < band.size(); ++j)
      if (band[j] >= 1 && in.matched(static_cast<Eigen::Index>(j)) != 0) s.tp_rank[j] = rank++;
    if (rank != s.true_positive_var->rows()) {
      throw Error(ErrorCode::kOther, "bootstrap: true_positive_var has " +
                                         std::to_string(s.true_positive_var->rows()) + " rows for " +
                                         std::to_string(rank) + " true positives");
    }
  }
  return s;
}

double Box(const std::optional<BoxArray>& wide, const std::optional<BoxArrayF>& single, Eigen::Index i,
           int k) {
  return wide ? (*wide)(i, k) : static_cast<double>((*single)(i, k));
}

// The variance (kappa for yaw) the group measures at position p, output k.
double VarianceAt(const EvaluationInput& in, const Sources& s, std::int64_t p, int k) {
  if (s.true_positive_var != nullptr) return (*s.true_positive_var)(s.tp_rank[static_cast<size_t>(p)], k);
  if (s.var != nullptr) return (*s.var)(p, k);
  return Box(in.var, in.f32.var, p, k);
}

void AddClassification(const EvaluationInput& in, const Sources& s, const ClassificationOptions& o,
                       std::int64_t p, std::int32_t frame, int band, CellRunsBuilder* bins,
                       CellRunsBuilder* totals) {
  const auto i = static_cast<Eigen::Index>(p);
  // As ComputeClassificationMetrics computes each row's terms.
  const double si = (*s.confidence)(i);
  const bool yi = in.matched(i) != 0;
  const double lq = LocalisationQuality(yi, in.center_dist(i), o.tau);
  const int b = std::clamp(static_cast<int>(std::floor(si * o.bins)), 0, o.bins - 1);
  const double c = std::clamp(si, o.clip, 1.0 - o.clip);
  const double y = yi ? 1.0 : 0.0;
  bins->Add<2>(static_cast<std::int64_t>(band - 1) * o.bins + b, frame, {si - y, si - lq});
  totals->Add<4>(band - 1, frame, {1.0, std::abs(si - lq), yi ? -std::log(c) : -std::log1p(-c), (c - y) * (c - y)});
}

struct TruePositive {
  double m2;
  std::int64_t position;
};

void AddRegression(const EvaluationInput& in, const Sources& s, const CoverageLevels& levels, std::int64_t p,
                   std::int32_t frame, int band, CellRunsBuilder* coverage, std::vector<TruePositive>* tps) {
  const auto i = static_cast<Eigen::Index>(p);
  const auto num_levels = static_cast<std::int64_t>(levels.levels.size());
  double m2 = 0.0;
  for (int k = 0; k < kBoxDims; ++k) {
    // As EvaluateRegression: gt - mu in double, then StandardisedResidual.
    const double d = Box(in.gt, in.f32.gt, i, k) - Box(in.mean, in.f32.mean, i, k);
    const double r = StandardisedResidual(d, 0.0, VarianceAt(in, s, p, k), k == kYawColumn);
    if (k < 3) m2 += r * r;
    const int bucket = CoverageBucket(std::abs(r), levels);
    coverage->AddCount((static_cast<std::int64_t>(band - 1) * kBoxDims + k) * num_levels + bucket, frame);
  }
  tps->push_back({m2, p});
}

// One class's tables while its rows come in, frame by frame.
struct ClassBuilder {
  CellRunsBuilder bins, totals, coverage;
  std::vector<TruePositive> tps;
};

// Empty tables for a class of `rows` selected rows, `true_positives` of them
// true positives.
ClassBuilder StartClass(size_t rows, size_t true_positives, int bands, const EvaluationOptions& options,
                        bool classification, bool regression) {
  const ClassificationOptions& o = options.classification;
  const auto num_levels = static_cast<std::int64_t>(LevelsOf(options.mca_variant).levels.size());
  const size_t table_rows = classification ? rows : 0;
  const size_t tp_rows = regression ? true_positives : 0;
  ClassBuilder out{CellRunsBuilder(classification ? static_cast<std::int64_t>(bands) * o.bins : 0, 2, table_rows),
                   CellRunsBuilder(classification ? bands : 0, 4, table_rows),
                   CellRunsBuilder(regression ? static_cast<std::int64_t>(bands) * kBoxDims * num_levels : 0, 0,
                                   tp_rows * kBoxDims),
                   {}};
  out.tps.reserve(tp_rows);
  return out;
}

ClassStatistics FinishClass(ClassBuilder&& builder, const FrameIndex& frames, const std::vector<std::int32_t>& band,
                            int bands) {
  std::vector<TruePositive>& tps = builder.tps;
  ClassStatistics out;
  out.bins = builder.bins.Finish();
  out.totals = builder.totals.Finish();
  out.coverage = builder.coverage.Finish();
  std::sort(tps.begin(), tps.end(), [](const TruePositive& a, const TruePositive& b) {
    return a.m2 < b.m2 || (a.m2 == b.m2 && a.position < b.position);
  });
  for (const TruePositive& tp : tps) {
    out.ks_frame.push_back(frames.of_row[static_cast<size_t>(tp.position)]);
    out.ks_band.push_back(band[static_cast<size_t>(tp.position)]);
    out.ks_cdf.push_back(math::ChiSquareCdf(tp.m2, 3.0));
  }
  // At most about 1024 blocks: their bounds cost a resample blocks x bands,
  // their rows' weights rows.
  const auto tp_rows = static_cast<std::int64_t>(tps.size());
  out.ks_block = std::max<std::int64_t>(32, (tp_rows + 1023) / 1024);
  const std::int64_t blocks = (tp_rows + out.ks_block - 1) / out.ks_block;
  CellRunsBuilder ks_blocks(blocks * bands, 0, static_cast<size_t>(tp_rows));
  for (std::int64_t e = 0; e < tp_rows; ++e) {
    const auto k = static_cast<size_t>(e);
    ks_blocks.AddCount(e / out.ks_block * bands + out.ks_band[k] - 1, out.ks_frame[k]);
  }
  out.ks_blocks = ks_blocks.Finish();
  for (std::int64_t k = 0; k < blocks; ++k) {
    out.ks_first_cdf.push_back(out.ks_cdf[static_cast<size_t>(k * out.ks_block)]);
    out.ks_last_cdf.push_back(out.ks_cdf[static_cast<size_t>(std::min(tp_rows, (k + 1) * out.ks_block) - 1)]);
  }
  return out;
}

}  // namespace

GroupStatistics BuildGroupStatistics(const EvaluationInput& in, const FrameIndex& frames,
                                     const std::vector<double>& ascending_thresholds,
                                     const EvaluationOptions& options,
                                     const EvaluationOverrides& overrides) {
  const Eigen::Index n = in.selection_score.size();
  if (static_cast<Eigen::Index>(frames.of_row.size()) != n)
    throw Error(ErrorCode::kOther, "bootstrap: the frame index is of other rows than the evaluation's input");
  GroupStatistics g;
  g.bands = static_cast<int>(ascending_thresholds.size());
  g.levels = static_cast<int>(LevelsOf(options.mca_variant).levels.size());
  const bool has_boxes = (in.mean || in.f32.mean) &&
                         (overrides.true_positive_var || overrides.var || in.var || in.f32.var) &&
                         (in.gt || in.f32.gt);
  g.classification = options.classification_metrics;
  g.regression = options.regression_metrics && has_boxes;
  // A row's band: how many of the thresholds select it (score >= t).
  std::vector<std::int32_t> band(static_cast<size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) {
    band[static_cast<size_t>(j)] = static_cast<std::int32_t>(
        std::upper_bound(ascending_thresholds.begin(), ascending_thresholds.end(), in.selection_score(j)) -
        ascending_thresholds.begin());
  }
  const Sources sources = SourcesOf(in, overrides, band);
  // One pass over the rows in frame order, each into its class's tables (a
  // class's rows come in the same order as class by class, and the rows'
  // columns are read once, in order).
  std::vector<size_t> rows(static_cast<size_t>(in.num_classes), 0), true_positives(rows.size(), 0);
  for (std::int64_t p : frames.by_frame) {
    if (band[static_cast<size_t>(p)] < 1) continue;
    const auto c = static_cast<size_t>(in.label(p));
    ++rows[c];
    true_positives[c] += in.matched(static_cast<Eigen::Index>(p)) != 0;
  }
  std::vector<ClassBuilder> builders;
  builders.reserve(rows.size());
  for (size_t c = 0; c < rows.size(); ++c)
    builders.push_back(StartClass(rows[c], true_positives[c], g.bands, options, g.classification, g.regression));
  const ClassificationOptions& o = options.classification;
  const CoverageLevels& levels = LevelsOf(options.mca_variant);
  for (std::int64_t p : frames.by_frame) {
    const int b = band[static_cast<size_t>(p)];
    if (b < 1) continue;
    ClassBuilder& k = builders[static_cast<size_t>(in.label(p))];
    const std::int32_t frame = frames.of_row[static_cast<size_t>(p)];
    if (g.classification) AddClassification(in, sources, o, p, frame, b, &k.bins, &k.totals);
    if (g.regression && in.matched(static_cast<Eigen::Index>(p)) != 0)
      AddRegression(in, sources, levels, p, frame, b, &k.coverage, &k.tps);
  }
  g.classes.resize(static_cast<size_t>(in.num_classes));
  tbb::parallel_for(0, in.num_classes, [&](int c) {
    g.classes[static_cast<size_t>(c)] = FinishClass(std::move(builders[static_cast<size_t>(c)]), frames, band, g.bands);
  });
  return g;
}

}  // namespace calib::bootstrap_detail
