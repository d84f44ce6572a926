#include "calib/matching.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/nuscenes_benchmark.hpp"

namespace calib {
namespace {

// Dense ids for the sample values of predictions and ground truth: the value
// minus the smallest where the values span a range not much larger than the
// rows (the usual frame indices), else the rank among the distinct values.
struct SampleIds {
  std::vector<std::int64_t> pred, gt;
  std::int64_t count = 0;
};

SampleIds DenseSampleIds(const Int64Array& pred, const Int64Array& gt) {
  SampleIds ids;
  const Eigen::Index rows = pred.size() + gt.size();
  if (rows == 0) return ids;
  std::int64_t lo = std::numeric_limits<std::int64_t>::max(), hi = std::numeric_limits<std::int64_t>::min();
  for (const Int64Array* a : {&pred, &gt}) {
    if (a->size() == 0) continue;
    lo = std::min(lo, a->minCoeff());
    hi = std::max(hi, a->maxCoeff());
  }
  const auto to_vector = [](const Int64Array& a) {
    return std::vector<std::int64_t>(a.data(), a.data() + a.size());
  };
  ids.pred = to_vector(pred);
  ids.gt = to_vector(gt);
  // hi - lo may overflow for extreme values: compare as unsigned.
  const auto span = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
  if (span <= 2 * static_cast<std::uint64_t>(rows) + 1024) {
    for (auto* v : {&ids.pred, &ids.gt})
      for (auto& s : *v) s = static_cast<std::int64_t>(static_cast<std::uint64_t>(s) - static_cast<std::uint64_t>(lo));
    ids.count = static_cast<std::int64_t>(span) + 1;
    return ids;
  }
  std::vector<std::int64_t> distinct(ids.pred);
  distinct.insert(distinct.end(), ids.gt.begin(), ids.gt.end());
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  for (auto* v : {&ids.pred, &ids.gt})
    for (auto& s : *v) s = std::lower_bound(distinct.begin(), distinct.end(), s) - distinct.begin();
  ids.count = static_cast<std::int64_t>(distinct.size());
  return ids;
}

// Stable counting sort of `rows` by key(row) in [0, keys).
template <typename Key>
std::vector<Eigen::Index> CountingSort(const std::vector<Eigen::Index>& rows, std::int64_t keys, Key key,
                                       std::vector<Eigen::Index>* begin_out = nullptr) {
  std::vector<Eigen::Index> begin(static_cast<size_t>(keys) + 1, 0);
  for (Eigen::Index r : rows) ++begin[static_cast<size_t>(key(r)) + 1];
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  std::vector<Eigen::Index> next(begin.begin(), begin.end() - 1), out(rows.size());
  for (Eigen::Index r : rows) out[static_cast<size_t>(next[static_cast<size_t>(key(r))]++)] = r;
  if (begin_out) *begin_out = std::move(begin);
  return out;
}

// Rows `rows` of every column of `a`, a column at a time (the arrays are
// column-major, so each pass reads one column and writes one), blocks of
// rows on every core: on 1.1 M predictions the gathers into fresh arrays
// (their page faults most of it) were a third of the serial time between
// the read and the matching.
constexpr size_t kGatherBlock = 1 << 16;

template <typename Array>
Array GatherRows(const Array& a, const std::vector<Eigen::Index>& rows) {
  Array out(static_cast<Eigen::Index>(rows.size()), a.cols());
  const size_t blocks = (rows.size() + kGatherBlock - 1) / kGatherBlock;
  tbb::parallel_for(size_t{0}, blocks * static_cast<size_t>(a.cols()), [&](size_t task) {
    const auto c = static_cast<Eigen::Index>(task / blocks);
    const size_t from = task % blocks * kGatherBlock, to = std::min(rows.size(), from + kGatherBlock);
    const auto* in = a.col(c).data();
    auto* o = out.col(c).data();
    for (size_t k = from; k < to; ++k) o[k] = in[rows[k]];
  });
  return out;
}

// f(k) for k in [0, n) on every core, in blocks (each k writes its own row).
template <typename F>
void ForEachRow(Eigen::Index n, const F& f) {
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, static_cast<Eigen::Index>(kGatherBlock)),
                    [&](const tbb::blocked_range<Eigen::Index>& r) {
                      for (Eigen::Index k = r.begin(); k < r.end(); ++k) f(k);
                    });
}

std::string SampleName(const RawDetections& raw, std::int64_t sample) {
  const auto s = static_cast<size_t>(sample);
  if (sample >= 0 && s < raw.sample_tokens.size()) return "sample '" + raw.sample_tokens[s] + "'";
  return "sample " + std::to_string(sample);
}

[[noreturn]] void RejectViolation(const std::string& source, const Violation& v) {
  std::ostringstream msg;
  msg << source << ": " << v.dataset;
  if (v.row >= 0) msg << ", row " << v.row;
  msg << ": " << v.rule;
  ThrowInvalidData(msg.str());
}

}  // namespace

std::vector<int> BenchmarkClassOfLabels(const std::vector<std::string>& class_names,
                                        const std::string& source) {
  std::vector<int> out;
  for (size_t c = 0; c < class_names.size(); ++c) {
    const auto index = nuscenes::ClassIndex(class_names[c]);
    if (!index) {
      std::string names;
      for (const auto& k : nuscenes::DetectionClasses()) names += (names.empty() ? "" : ", ") + std::string(k.name);
      ThrowInvalidData(source + ": class name '" + class_names[c] + "' (index " + std::to_string(c) +
                       ") is not a nuScenes detection class; the classes are " + names);
    }
    out.push_back(*index);
  }
  return out;
}

std::vector<Eigen::Index> RowsEvaluated(const BoxSet& boxes, const std::vector<int>& benchmark_class,
                                        bool class_range, const Eigen::ArrayXi* num_pts) {
  const auto& classes = nuscenes::DetectionClasses();
  std::vector<Eigen::Index> rows;
  rows.reserve(static_cast<size_t>(boxes.size()));
  for (Eigen::Index i = 0; i < boxes.size(); ++i) {
    if (class_range) {
      // EvalBox.ego_dist: np.sqrt(np.sum(ego_translation[:2] ** 2)).
      const double ex = boxes.ego_offset(i, 0), ey = boxes.ego_offset(i, 1);
      const double ego_dist = std::sqrt(ex * ex + ey * ey);
      const double range = classes[static_cast<size_t>(benchmark_class[static_cast<size_t>(boxes.label(i))])].range;
      if (!(ego_dist < range)) continue;
    }
    if (num_pts && (*num_pts)(i) == 0) continue;
    rows.push_back(i);
  }
  return rows;
}

BoxSet TakeRows(const BoxSet& b, const std::vector<Eigen::Index>& rows) {
  BoxSet out;
  out.sample = GatherRows(b.sample, rows);
  out.label = GatherRows(b.label, rows);
  out.box = GatherRows(b.box, rows);
  out.velocity = GatherRows(b.velocity, rows);
  out.attribute = GatherRows(b.attribute, rows);
  out.ego_offset = GatherRows(b.ego_offset, rows);
  return out;
}

GroundTruth TakeRows(const GroundTruth& g, const std::vector<Eigen::Index>& rows) {
  GroundTruth out;
  static_cast<BoxSet&>(out) = TakeRows(static_cast<const BoxSet&>(g), rows);
  out.num_pts = GatherRows(g.num_pts, rows);
  return out;
}

// --- the greedy matching ---------------------------------------------------------

MatchIndex::MatchIndex(const BoxSet& predictions, const Eigen::ArrayXd& score,
                       const BoxSet& ground_truth, int num_labels)
    : pred_(predictions), gt_(ground_truth), num_labels_(num_labels) {
  const SampleIds ids = DenseSampleIds(predictions.sample, ground_truth.sample);
  const Eigen::Index n = predictions.size();
  // The devkit's list puts a sample's boxes where its first prediction is.
  std::vector<Eigen::Index> first_row(static_cast<size_t>(ids.count), n);
  for (Eigen::Index i = n - 1; i >= 0; --i) first_row[static_cast<size_t>(ids.pred[static_cast<size_t>(i)])] = i;

  std::vector<Eigen::Index> all(static_cast<size_t>(n));
  std::iota(all.begin(), all.end(), Eigen::Index{0});
  order_ = CountingSort(all, num_labels, [&](Eigen::Index r) { return predictions.label(r); }, &label_begin_);
  // The sort keys are gathered next to each row first: sorting the rows
  // through the score and first-row arrays was a cache miss a comparison.
  // The order is total (rows are distinct), so it is the same whatever the
  // sort's algorithm.
  struct SortKey {
    double score;
    Eigen::Index first_row, row;
  };
  tbb::parallel_for(0, num_labels, [&](int c) {
    const auto begin = static_cast<size_t>(label_begin_[static_cast<size_t>(c)]);
    const auto end = static_cast<size_t>(label_begin_[static_cast<size_t>(c) + 1]);
    std::vector<SortKey> keys(end - begin);
    for (size_t k = begin; k < end; ++k) {
      const Eigen::Index r = order_[k];
      keys[k - begin] = {score(r), first_row[static_cast<size_t>(ids.pred[static_cast<size_t>(r)])], r};
    }
    std::sort(keys.begin(), keys.end(), [](const SortKey& a, const SortKey& b) {
      if (a.score != b.score) return a.score > b.score;
      if (a.first_row != b.first_row) return a.first_row > b.first_row;
      return a.row > b.row;
    });
    for (size_t k = begin; k < end; ++k) order_[k] = keys[k - begin].row;
  });

  std::vector<Eigen::Index> gt_all(static_cast<size_t>(ground_truth.size()));
  std::iota(gt_all.begin(), gt_all.end(), Eigen::Index{0});
  gt_count_.assign(static_cast<size_t>(num_labels), 0);
  for (Eigen::Index g = 0; g < ground_truth.size(); ++g) ++gt_count_[static_cast<size_t>(ground_truth.label(g))];
  const std::vector<Eigen::Index> by_label =
      CountingSort(gt_all, num_labels, [&](Eigen::Index r) { return ground_truth.label(r); });
  std::vector<Eigen::Index> gt_begin;
  gt_sorted_ = CountingSort(by_label, ids.count,
                            [&](Eigen::Index r) { return ids.gt[static_cast<size_t>(r)]; }, &gt_begin);
  gt_x_.resize(gt_sorted_.size());
  gt_y_.resize(gt_sorted_.size());
  gt_label_.resize(gt_sorted_.size());
  for (size_t s = 0; s < gt_sorted_.size(); ++s) {
    gt_x_[s] = ground_truth.box(gt_sorted_[s], 0);
    gt_y_[s] = ground_truth.box(gt_sorted_[s], 1);
    gt_label_[s] = ground_truth.label(gt_sorted_[s]);
  }
  IndexRuns(ids.pred, gt_begin);
}

void MatchIndex::IndexRuns(const std::vector<std::int64_t>& pred_sample_id, const std::vector<Eigen::Index>& gt_begin) {
  // Two passes, so that neither chases rows at random more than once per
  // prediction: first each prediction's run found in row order (its sample's
  // ground truth is a contiguous stretch of gt_label_, sorted by label), into
  // one record per row; then the records gathered in matching order. The
  // runs are those of a scan in matching order: the same bits, and no
  // thread writes another's slot (profiled: this was 8 % of `calib evaluate`
  // on raw predictions, most of it cache misses).
  struct RowRun {
    double x, y;
    Eigen::Index begin, end;
  };
  const auto rows = static_cast<size_t>(pred_.size());
  std::vector<RowRun> by_row(rows);
  const int* label_sorted = gt_label_.data();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, rows, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const auto id = static_cast<size_t>(pred_sample_id[i]);
      const int label = pred_.label(static_cast<Eigen::Index>(i));
      const auto range = std::equal_range(label_sorted + gt_begin[id], label_sorted + gt_begin[id + 1], label);
      by_row[i] = {pred_.box(static_cast<Eigen::Index>(i), 0), pred_.box(static_cast<Eigen::Index>(i), 1),
                   range.first - label_sorted, range.second - label_sorted};
    }
  });
  const size_t n = order_.size();
  pred_x_.resize(n);
  pred_y_.resize(n);
  run_begin_.resize(n);
  run_end_.resize(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      const RowRun& run = by_row[static_cast<size_t>(order_[k])];
      pred_x_[k] = run.x;
      pred_y_[k] = run.y;
      run_begin_[k] = run.begin;
      run_end_[k] = run.end;
    }
  });
}

std::span<const Eigen::Index> MatchIndex::ClassOrder(int label) const {
  const auto begin = static_cast<size_t>(label_begin_[static_cast<size_t>(label)]);
  const auto end = static_cast<size_t>(label_begin_[static_cast<size_t>(label) + 1]);
  return {order_.data() + begin, end - begin};
}

Eigen::Index MatchIndex::GroundTruthCount(int label) const { return gt_count_[static_cast<size_t>(label)]; }

// The devkit's match of the prediction at position k to ground truth s.
void MatchIndex::Take(size_t k, Eigen::Index s, double distance, std::vector<std::uint8_t>& taken, Matches& out) const {
  taken[static_cast<size_t>(s)] = 1;
  const Eigen::Index p = order_[k];
  out.gt_row(p) = gt_sorted_[static_cast<size_t>(s)];
  out.distance(p) = distance;
}

void MatchIndex::MatchClass(int label, double threshold, std::vector<std::uint8_t>& taken,
                            Matches& out) const {
  const auto first = static_cast<size_t>(label_begin_[static_cast<size_t>(label)]);
  const auto last = static_cast<size_t>(label_begin_[static_cast<size_t>(label) + 1]);
  for (size_t k = first; k < last; ++k) {
    const double px = pred_x_[k], py = pred_y_[k];
    double best = std::numeric_limits<double>::infinity(), best_squared = best;
    Eigen::Index best_at = -1;
    for (Eigen::Index s = run_begin_[k]; s < run_end_[k]; ++s) {
      if (taken[static_cast<size_t>(s)]) continue;
      // np.linalg.norm(pred[:2] - gt[:2]): sqrt of the dot product, in that order.
      const double dx = px - gt_x_[static_cast<size_t>(s)];
      const double dy = py - gt_y_[static_cast<size_t>(s)];
      const double squared = dx * dx + dy * dy;
      // sqrt is monotone, so a candidate no nearer in squares is no nearer
      // in distance; the root is taken only for the others, and compared as
      // the devkit compares it (two squares may share a root: the first stays).
      if (!(squared < best_squared)) continue;
      const double d = std::sqrt(squared);
      if (d < best) {
        best = d;
        best_squared = squared;
        best_at = s;
      }
    }
    if (best < threshold) Take(k, best_at, best, taken, out);
  }
}

// Only a ground truth box nearer than the threshold can be matched, and
// the nearest untaken box is nearer than the threshold exactly when the
// nearest untaken box among those nearer is (the same box, ties to the
// first in run order either way). So several thresholds need the full runs
// once: each threshold then walks the boxes nearer than the largest.
std::optional<MatchIndex::Near> MatchIndex::NearerThan(double reach) const {
  const size_t n = order_.size();
  if (gt_sorted_.size() > static_cast<size_t>(std::numeric_limits<std::int32_t>::max())) return std::nullopt;
  // A pair whose squares exceed reach^2 by more than rounding has a root of
  // at least reach: the root is taken for the others only, and compared as
  // MatchClass compares it.
  const double reach_squared = reach * reach * (1 + 1e-12);
  const auto near = [&](size_t k, Eigen::Index s, double* distance) {
    const double dx = pred_x_[k] - gt_x_[static_cast<size_t>(s)];
    const double dy = pred_y_[k] - gt_y_[static_cast<size_t>(s)];
    const double squared = dx * dx + dy * dy;
    if (!(squared < reach_squared)) return false;
    *distance = std::sqrt(squared);
    return *distance < reach;
  };
  Near out;
  out.begin.assign(n + 1, 0);
  constexpr size_t kBlock = 1 << 14;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kBlock), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      double d;
      for (Eigen::Index s = run_begin_[k]; s < run_end_[k]; ++s) out.begin[k + 1] += near(k, s, &d) ? 1 : 0;
    }
  });
  std::uint64_t total = 0;
  for (size_t k = 0; k <= n; ++k) {
    total += out.begin[k];
    if (total > std::numeric_limits<std::uint32_t>::max()) return std::nullopt;
    out.begin[k] = static_cast<std::uint32_t>(total);
  }
  out.at.resize(static_cast<size_t>(out.begin[n]));
  out.distance.resize(out.at.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kBlock), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k < r.end(); ++k) {
      auto j = static_cast<size_t>(out.begin[k]);
      for (Eigen::Index s = run_begin_[k]; s < run_end_[k]; ++s) {
        double d;
        if (!near(k, s, &d)) continue;
        out.at[j] = static_cast<std::int32_t>(s);
        out.distance[j++] = d;
      }
    }
  });
  return out;
}

void MatchIndex::MatchClassNear(int label, double threshold, const Near& near, std::vector<std::uint8_t>& taken,
                                Matches& out) const {
  const auto first = static_cast<size_t>(label_begin_[static_cast<size_t>(label)]);
  const auto last = static_cast<size_t>(label_begin_[static_cast<size_t>(label) + 1]);
  for (size_t k = first; k < last; ++k) {
    double best = std::numeric_limits<double>::infinity();
    Eigen::Index best_at = -1;
    for (auto j = static_cast<size_t>(near.begin[k]); j < static_cast<size_t>(near.begin[k + 1]); ++j) {
      const Eigen::Index s = near.at[j];
      if (taken[static_cast<size_t>(s)] || !(near.distance[j] < best)) continue;
      best = near.distance[j];
      best_at = s;
    }
    if (best < threshold) Take(k, best_at, best, taken, out);
  }
}

Matches MatchIndex::Match(double threshold) const { return std::move(Match(std::span(&threshold, 1))[0]); }

std::vector<Matches> MatchIndex::Match(std::span<const double> thresholds) const {
  const Eigen::Index n = pred_.size();
  const size_t t_count = thresholds.size();
  std::vector<Matches> out(t_count);
  std::vector<std::vector<std::uint8_t>> taken(t_count);
  for (size_t t = 0; t < t_count; ++t) {
    out[t].gt_row = Int64Array::Constant(n, -1);
    out[t].distance = Eigen::ArrayXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
    taken[t].assign(static_cast<size_t>(gt_.size()), 0);
  }
  // Classes take disjoint ground truth and write disjoint rows.
  if (t_count == 1) {
    tbb::parallel_for(0, num_labels_, [&](int c) { MatchClass(c, thresholds[0], taken[0], out[0]); });
    return out;
  }
  const std::optional<Near> near = NearerThan(*std::max_element(thresholds.begin(), thresholds.end()));
  tbb::parallel_for(size_t{0}, t_count * static_cast<size_t>(num_labels_), [&](size_t task) {
    const size_t t = task / static_cast<size_t>(num_labels_);
    const int c = static_cast<int>(task % static_cast<size_t>(num_labels_));
    if (near) {
      MatchClassNear(c, thresholds[t], *near, taken[t], out[t]);
    } else {
      MatchClass(c, thresholds[t], taken[t], out[t]);
    }
  });
  return out;
}

// --- calib match -------------------------------------------------------------------

bool MatchOptions::IsValid(std::string* why) const {
  if (!(match_distance > 0) || !std::isfinite(match_distance)) {
    if (why) *why = "the match distance must be a positive number of metres";
    return false;
  }
  if (!(logit_clip > 0 && logit_clip < 0.5)) {
    if (why) *why = "logit_clip must lie in (0, 0.5)";
    return false;
  }
  return true;
}

void CheckRawDetections(const RawDetections& raw, const std::string& source) {
  BenchmarkClassOfLabels(raw.class_names, source + ": class_names");
  const int classes = static_cast<int>(raw.class_names.size());
  const int attributes = static_cast<int>(raw.attribute_names.size());
  if (auto v = FindPredictionViolation(raw.predictions, classes, attributes, RowPasses::kParallel))
    RejectViolation(source, *v);
  if (auto v = FindGroundTruthViolation(raw.ground_truth, classes, attributes, RowPasses::kParallel))
    RejectViolation(source, *v);
  // The devkit's load_prediction allows at most 500 boxes per sample; the
  // smallest sample over it is named. Counted through dense ids (a sort of
  // 1.1 M rows was 35 ms of the serial path).
  const SampleIds ids = DenseSampleIds(raw.predictions.sample, Int64Array());
  std::vector<std::int64_t> boxes(static_cast<size_t>(ids.count), 0), first(static_cast<size_t>(ids.count), -1);
  for (size_t i = 0; i < ids.pred.size(); ++i) {
    const auto id = static_cast<size_t>(ids.pred[i]);
    if (boxes[id]++ == 0) first[id] = static_cast<std::int64_t>(i);
  }
  for (size_t id = 0; id < boxes.size(); ++id) {
    if (boxes[id] > nuscenes::kMaxBoxesPerSample) {
      ThrowInvalidData(source + ": " + SampleName(raw, raw.predictions.sample(first[id])) + " has " +
                       std::to_string(boxes[id]) + " predictions; the nuScenes benchmark allows at most " +
                       std::to_string(nuscenes::kMaxBoxesPerSample) +
                       " per sample (keep the highest-scoring 500)");
    }
  }
}

namespace {

// `pred` gives its sample, label and box columns to the output (moved, not
// copied: it is not used after).
Detections SectionThreeRows(const RawDetections& raw, const std::vector<Eigen::Index>& kept,
                            BoxSet&& pred, const GroundTruth& gt, const Matches& m,
                            const MatchOptions& options) {
  const Predictions& p = raw.predictions;
  const auto n = static_cast<Eigen::Index>(kept.size());
  Detections d;
  d.class_names = raw.class_names;
  d.split = raw.split;
  d.corruption = raw.corruption;
  d.severity = raw.severity;
  if (p.logit) {
    d.logit = GatherRows(*p.logit, kept);
  } else {
    d.logit.resize(n);
    ForEachRow(n, [&](Eigen::Index k) {
      const double s = std::clamp(p.score(kept[static_cast<size_t>(k)]), options.logit_clip, 1.0 - options.logit_clip);
      d.logit(k) = std::log(s) - std::log1p(-s);
    });
  }
  d.matched = (m.gt_row >= 0).cast<std::uint8_t>();
  d.center_dist = m.distance;
  d.ego_dist.emplace(n);
  ForEachRow(n, [&](Eigen::Index k) {
    const double ex = pred.ego_offset(k, 0), ey = pred.ego_offset(k, 1);
    (*d.ego_dist)(k) = std::sqrt(ex * ex + ey * ey);
  });
  BoxArray gt_box(n, kBoxDims);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int c = 0; c < kBoxDims; ++c) {
    const double* in = gt.box.col(c).data();
    double* o = gt_box.col(c).data();
    ForEachRow(n, [&](Eigen::Index k) { o[k] = m.gt_row(k) >= 0 ? in[m.gt_row(k)] : nan; });
  }
  d.gt = std::move(gt_box);
  d.prediction_index = Eigen::Map<const Int64Array>(kept.data(), n);
  if (p.density) d.density = GatherRows(*p.density, kept);
  if (p.z_dens) d.z_dens = GatherRows(*p.z_dens, kept);
  if (p.var) d.var = GatherRows(*p.var, kept);
  d.sample = std::move(pred.sample);
  d.label = std::move(pred.label);
  d.mean = std::move(pred.box);
  return d;
}

}  // namespace

MatchedDetections MatchToDetections(RawDetections&& raw, const MatchOptions& options, const std::string& source) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("match: " + why);
  CheckRawDetections(raw, source);
  const std::vector<int> classes = BenchmarkClassOfLabels(raw.class_names, source);
  Predictions& p = raw.predictions;
  const std::vector<Eigen::Index> kept = RowsEvaluated(p, classes, options.class_range);
  const std::vector<Eigen::Index> gt_kept =
      RowsEvaluated(raw.ground_truth, classes, options.class_range, &raw.ground_truth.num_pts);

  // Each input array is released once what is kept of it is gathered, so
  // that the input and the output are not both held whole.
  MatchedDetections out;
  out.truth.ground_truth = TakeRows(raw.ground_truth, gt_kept);
  raw.ground_truth = GroundTruth{};
  out.truth.attribute_names = raw.attribute_names;
  out.truth.sample_tokens = raw.sample_tokens;
  out.truth.class_range = options.class_range;
  BoxSet pred = TakeRows(static_cast<const BoxSet&>(p), kept);
  static_cast<BoxSet&>(p) = BoxSet{};
  out.truth.score = GatherRows(p.score, kept);

  const Matches m = MatchIndex(pred, out.truth.score, out.truth.ground_truth,
                               static_cast<int>(raw.class_names.size()))
                        .Match(options.match_distance);
  out.truth.velocity = std::move(pred.velocity);
  out.truth.attribute = std::move(pred.attribute);
  const Eigen::Index kept_rows = pred.size();
  out.detections = SectionThreeRows(raw, kept, std::move(pred), out.truth.ground_truth, m, options);
  if (p.query) {
    out.query = QueryArray(kept_rows, p.query->cols());
    for (Eigen::Index k = 0; k < kept_rows; ++k) out.query->row(k) = p.query->row(kept[static_cast<size_t>(k)]);
  }
  return out;
}

MatchedDetections MatchToDetections(const RawDetections& raw, const MatchOptions& options,
                                    const std::string& source) {
  return MatchToDetections(RawDetections(raw), options, source);
}

}  // namespace calib
