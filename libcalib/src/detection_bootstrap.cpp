#include "calib/detection_bootstrap.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/error.hpp"
#include "calib/matching.hpp"
#include "detection_metrics_detail.hpp"
#include "numpy_semantics.hpp"

namespace calib {

using detection_detail::MetricData;
using nuscenes::kNumClasses;
using nuscenes::kNumDistances;
using nuscenes::kNumTpErrors;
using nuscenes::kRecallPoints;
constexpr int kTp = nuscenes::kTpDistanceIndex;

namespace {

// What a resample's walk of one class keeps: per distance the counts, and
// at each count T of true positives that a recall point reads, the false
// positives before true positive T + 1 and the scores of that step and the
// one before it (np.interp's two ends at that recall point).
struct WalkState {
  std::array<std::int64_t, kNumDistances> tp{}, fp{};
  std::array<size_t, kNumDistances> next{};  // next entry of `needed` to record
  std::array<std::vector<std::int64_t>, kNumDistances> fp_at;
  std::array<std::vector<double>, kNumDistances> score_before, score_at;
  bool any_step = false;
  std::uint8_t first_matched = 0;
  double first_score = 0, last_score = 0;
  // The expanded matches at 2 m, in order: accumulate's match_data.
  std::vector<double> match_conf;
  std::array<std::vector<double>, kNumTpErrors> match_values;
};

// Buffers one thread reuses.
struct Scratch {
  std::vector<std::int64_t> needed;   // distinct T, ascending
  std::vector<size_t> needed_of;      // recall point -> index into needed
  WalkState state;
};

// T(x): the most true positives t with t / npos <= x in double arithmetic
// (the devkit's rec = tp / float(npos)), so that np.interp's last index
// with rec <= x is the step before true positive T + 1.
std::int64_t TruePositivesAtRecall(double x, std::int64_t npos) {
  const double n = static_cast<double>(npos);
  auto t = static_cast<std::int64_t>(std::floor(x * n));
  while (static_cast<double>(t + 1) / n <= x) ++t;
  while (t > 0 && static_cast<double>(t) / n > x) --t;
  return t;
}

void NeededCounts(std::int64_t npos, Scratch* s) {
  static const std::vector<double> recall = numpy::Linspace01(kRecallPoints);
  s->needed.clear();
  s->needed_of.resize(recall.size());
  for (size_t i = 0; i < recall.size(); ++i) {
    const std::int64_t t = TruePositivesAtRecall(recall[i], npos);
    if (s->needed.empty() || s->needed.back() != t) s->needed.push_back(t);
    s->needed_of[i] = s->needed.size() - 1;
  }
}

void ResetState(const Scratch& s, WalkState* w) {
  w->tp.fill(0);
  w->fp.fill(0);
  w->next.fill(0);
  for (int t = 0; t < kNumDistances; ++t) {
    w->fp_at[static_cast<size_t>(t)].assign(s.needed.size(), 0);
    w->score_before[static_cast<size_t>(t)].assign(s.needed.size(), 0.0);
    w->score_at[static_cast<size_t>(t)].assign(s.needed.size(), 0.0);
  }
  w->any_step = false;
  w->match_conf.clear();
  for (auto& v : w->match_values) v.clear();
}

// `copies` consecutive steps of entry k at distance t: true positives
// tp + 1 .. tp + copies, recorded where a recall point reads them (the step
// before the first of them is the previous step, before the others one of
// the copies).
void TakeCopies(const std::vector<std::int64_t>& needed, int t, bool matched, double score, std::int64_t copies,
                double previous_score, WalkState* w) {
  const auto d = static_cast<size_t>(t);
  if (!matched) {
    w->fp[d] += copies;
    return;
  }
  const std::int64_t first = w->tp[d];
  while (w->next[d] < needed.size() && needed[w->next[d]] < first + copies) {
    const size_t u = w->next[d]++;
    w->fp_at[d][u] = w->fp[d];
    w->score_before[d][u] = needed[u] == first ? previous_score : score;
    w->score_at[d][u] = score;
  }
  w->tp[d] += copies;
}

void TakeEntry(const DetectionBootstrap::ClassWalk& c, const std::vector<std::int64_t>& needed, size_t k,
               std::int64_t copies, WalkState* w) {
  const double score = c.score[k];
  const std::uint8_t matched = c.matched[k];
  if (!w->any_step) {
    w->any_step = true;
    w->first_matched = matched;
    w->first_score = score;
    w->last_score = std::numeric_limits<double>::quiet_NaN();  // no step before the first
  }
  for (int t = 0; t < kNumDistances; ++t) TakeCopies(needed, t, (matched >> t) & 1, score, copies, w->last_score, w);
  w->last_score = score;
  if (c.tp_row[k] < 0) return;
  const double* v = c.tp_values.data() + static_cast<size_t>(c.tp_row[k]) * kNumTpErrors;
  for (std::int64_t q = 0; q < copies; ++q) {
    w->match_conf.push_back(score);
    for (int e = 0; e < kNumTpErrors; ++e) w->match_values[static_cast<size_t>(e)].push_back(v[e]);
  }
}

// The class's steps in the resample's order: a run of one frame's equal
// scores is taken as often as the frame is drawn (one entry: its copies at
// once; more: the run again and again, as the copies follow each other).
void Walk(const DetectionBootstrap::ClassWalk& c, std::span<const std::int32_t> counts, Scratch* s) {
  WalkState* w = &s->state;
  ResetState(*s, w);
  for (size_t r = 0; r + 1 < c.run_begin.size(); ++r) {
    const auto begin = static_cast<size_t>(c.run_begin[r]), end = static_cast<size_t>(c.run_begin[r + 1]);
    const std::int64_t copies = counts[static_cast<size_t>(c.frame[begin])];
    if (copies == 0) continue;
    if (end - begin == 1) {
      TakeEntry(c, s->needed, begin, copies, w);
      continue;
    }
    for (std::int64_t q = 0; q < copies; ++q)
      for (size_t k = begin; k < end; ++k) TakeEntry(c, s->needed, k, 1, w);
  }
}

// accumulate's curves at distance t from the walk, as np.interp reads the
// steps' recall, precision and confidence at the 101 recall points.
MetricData Curves(const Scratch& s, int t, std::int64_t npos) {
  const WalkState& w = s.state;
  const auto d = static_cast<size_t>(t);
  const std::int64_t tp_total = w.tp[d];
  if (tp_total == 0) return detection_detail::NoPredictions();  // no match: the devkit's no_predictions()
  static const std::vector<double> recall = numpy::Linspace01(kRecallPoints);
  const double n = static_cast<double>(npos);
  const auto precision = [](std::int64_t tp, std::int64_t fp) {
    return static_cast<double>(tp) / (static_cast<double>(fp) + static_cast<double>(tp));
  };
  const std::int64_t tp0 = (w.first_matched >> t) & 1;
  const double rec0 = static_cast<double>(tp0) / n, prec0 = precision(tp0, 1 - tp0);
  const double rec_last = static_cast<double>(tp_total) / n, prec_last = precision(tp_total, w.fp[d]);
  MetricData md;
  md.precision.resize(recall.size());
  md.confidence.resize(recall.size());
  for (size_t i = 0; i < recall.size(); ++i) {
    const double x = recall[i];
    double p, c;
    if (x > rec_last) {
      p = c = 0.0;  // right=0
    } else if (x < rec0) {
      p = prec0;  // left: the first step's
      c = w.first_score;
    } else if (const std::int64_t T = s.needed[s.needed_of[i]]; T >= tp_total) {
      p = prec_last;  // x is the last step's recall
      c = w.last_score;
    } else {
      const size_t u = s.needed_of[i];
      const std::int64_t fp = w.fp_at[d][u];
      const double x0 = static_cast<double>(T) / n, x1 = static_cast<double>(T + 1) / n;
      p = numpy::InterpSegment(x, x0, x1, precision(T, fp), precision(T + 1, fp));
      c = numpy::InterpSegment(x, x0, x1, w.score_before[d][u], w.score_at[d][u]);
    }
    md.precision[i] = p;
    md.confidence[i] = c;
  }
  if (t == kTp) detection_detail::TpCurves(w.match_conf, w.match_values, &md);
  return md;
}

void ClassFigures(const DetectionBootstrap::ClassWalk& c, int benchmark_class, std::span<const std::int32_t> counts,
                  Scratch* s, DetectionQuality* q) {
  std::int64_t npos = 0;
  for (const auto& [frame, boxes] : c.ground_truth) npos += boxes * counts[static_cast<size_t>(frame)];
  if (!c.present || npos == 0) {
    const MetricData none = detection_detail::NoPredictions();
    for (int t = 0; t < kNumDistances; ++t) detection_detail::StoreClassFigures(none, benchmark_class, t, q);
    return;
  }
  NeededCounts(npos, s);
  Walk(c, counts, s);
  for (int t = 0; t < kNumDistances; ++t)
    detection_detail::StoreClassFigures(Curves(*s, t, npos), benchmark_class, t, q);
}

}  // namespace

DetectionBootstrap::DetectionBootstrap(const BoxSet& predictions, const Eigen::ArrayXd& score,
                                       const BoxSet& ground_truth, const std::vector<std::string>& class_names,
                                       const FrameIndex& frames)
    : num_frames_(frames.size()), classes_(kNumClasses) {
  if (score.size() != predictions.size())
    throw Error(ErrorCode::kOther, "DetectionBootstrap: one score per prediction is needed");
  const std::vector<int> benchmark = BenchmarkClassOfLabels(class_names, "class_names");
  const int num_labels = static_cast<int>(class_names.size());
  const MatchIndex index(predictions, score, ground_truth, num_labels);
  const std::vector<Matches> matches = index.Match(nuscenes::kDistances);
  const auto frame_of = [&](std::int64_t sample) {
    const std::int32_t f = frames.FrameOf(sample);
    if (f < 0) throw Error(ErrorCode::kOther, "DetectionBootstrap: a sample value that is no frame of the resamples");
    return f;
  };
  // The label of each benchmark class (the last, as EvaluateDetectionQuality
  // takes it).
  std::array<int, kNumClasses> label_of{};
  label_of.fill(-1);
  for (int l = 0; l < num_labels; ++l) label_of[static_cast<size_t>(benchmark[static_cast<size_t>(l)])] = l;
  const auto& rules = nuscenes::DetectionClasses();
  tbb::parallel_for(0, kNumClasses, [&](int bc) {
    ClassWalk& c = classes_[static_cast<size_t>(bc)];
    const int label = label_of[static_cast<size_t>(bc)];
    if (label < 0) return;
    c.present = true;
    const Matches& at_tp = matches[static_cast<size_t>(kTp)];
    for (const Eigen::Index p : index.ClassOrder(label)) {
      c.frame.push_back(frame_of(predictions.sample(p)));
      c.score.push_back(score(p));
      std::uint8_t bits = 0;
      for (int t = 0; t < kNumDistances; ++t)
        bits |= static_cast<std::uint8_t>((matches[static_cast<size_t>(t)].gt_row(p) >= 0 ? 1 : 0) << t);
      c.matched.push_back(bits);
      if (at_tp.gt_row(p) < 0) {
        c.tp_row.push_back(-1);
        continue;
      }
      c.tp_row.push_back(static_cast<std::int32_t>(c.tp_values.size() / kNumTpErrors));
      const auto v = detection_detail::TpValues(predictions, p, ground_truth, at_tp.gt_row(p), at_tp.distance(p),
                                                rules[static_cast<size_t>(bc)].orientation_period);
      c.tp_values.insert(c.tp_values.end(), v.begin(), v.end());
    }
    for (size_t k = 0; k < c.frame.size(); ++k)
      if (k == 0 || c.frame[k] != c.frame[k - 1] || c.score[k] != c.score[k - 1])
        c.run_begin.push_back(static_cast<std::int32_t>(k));
    c.run_begin.push_back(static_cast<std::int32_t>(c.frame.size()));
    std::vector<std::int64_t> boxes(static_cast<size_t>(frames.size()), 0);
    for (Eigen::Index g = 0; g < ground_truth.size(); ++g)
      if (ground_truth.label(g) == label) ++boxes[static_cast<size_t>(frame_of(ground_truth.sample(g)))];
    for (size_t f = 0; f < boxes.size(); ++f)
      if (boxes[f] > 0) c.ground_truth.emplace_back(static_cast<std::int32_t>(f), boxes[f]);
  });
}

DetectionQuality DetectionBootstrap::Resampled(std::span<const std::int32_t> counts) const {
  if (static_cast<std::int64_t>(counts.size()) != num_frames_)
    throw Error(ErrorCode::kOther, "DetectionBootstrap: one count a frame is needed");
  DetectionQuality q;
  Scratch scratch;
  for (int bc = 0; bc < kNumClasses; ++bc) ClassFigures(classes_[static_cast<size_t>(bc)], bc, counts, &scratch, &q);
  detection_detail::Summarise(q);
  for (const ClassWalk& c : classes_) {
    for (size_t k = 0; k < c.frame.size(); ++k) {
      const std::int64_t w = counts[static_cast<size_t>(c.frame[k])];
      q.n_predictions += w;
      q.n_true_positives += c.tp_row[k] >= 0 ? w : 0;
    }
    for (const auto& [frame, boxes] : c.ground_truth) q.n_ground_truth += boxes * counts[static_cast<size_t>(frame)];
  }
  return q;
}

DetectionReplicates DetectionBootstrap::Replicate(const Resamples& resamples) const {
  if (resamples.num_frames() != num_frames_)
    throw Error(ErrorCode::kOther, "DetectionBootstrap: the resamples are of other frames");
  const int replicates = resamples.replicates();
  DetectionReplicates out;
  out.mean_ap.resize(static_cast<size_t>(replicates));
  out.nd_score.resize(static_cast<size_t>(replicates));
  struct Buffers {
    std::vector<double> weights;
    std::vector<std::int32_t> counts;
    Scratch scratch;
  };
  tbb::enumerable_thread_specific<Buffers> buffers;
  tbb::parallel_for(0, replicates, [&](int r) {
    Buffers& b = buffers.local();
    b.weights.resize(static_cast<size_t>(num_frames_));
    b.counts.resize(static_cast<size_t>(num_frames_));
    resamples.Weights(r, 1, 1, b.weights.data());
    for (size_t f = 0; f < b.counts.size(); ++f) b.counts[f] = static_cast<std::int32_t>(b.weights[f]);
    DetectionQuality q;
    for (int bc = 0; bc < kNumClasses; ++bc) ClassFigures(classes_[static_cast<size_t>(bc)], bc, b.counts, &b.scratch, &q);
    detection_detail::Summarise(q);
    out.mean_ap[static_cast<size_t>(r)] = q.mean_ap;
    out.nd_score[static_cast<size_t>(r)] = q.nd_score;
  });
  return out;
}

DetectionIntervals DetectionIntervalsOf(const DetectionQuality& point, const DetectionReplicates& replicates,
                                        double confidence, IntervalKind kind) {
  DetectionIntervals out;
  out.mean_ap = BootstrapInterval(replicates.mean_ap, point.mean_ap, confidence, kind);
  out.nd_score = BootstrapInterval(replicates.nd_score, point.nd_score, confidence, kind);
  return out;
}

std::vector<DetectionComparison> CompareDetection(const std::vector<const Artefact*>& artefacts,
                                                  const std::vector<const DetectionQuality*>& points,
                                                  const std::vector<const DetectionReplicates*>& replicates,
                                                  double confidence, IntervalKind kind) {
  if (points.size() != artefacts.size() + 1 || replicates.size() != points.size())
    throw Error(ErrorCode::kOther, "CompareDetection: one evaluation an artefact, and the detector's first");
  std::vector<DetectionComparison> out;
  for (const ComparedPair& p : PairsToCompare(artefacts)) {
    if (!p.classification) continue;
    const auto compare = [&](const char* name, double DetectionQuality::*figure,
                             std::vector<double> DetectionReplicates::*values) {
      out.push_back({p.a, p.b, name,
                     ComparePairedValues(points[p.a]->*figure, points[p.b]->*figure, replicates[p.a]->*values,
                                         replicates[p.b]->*values, /*higher_better=*/true, confidence, kind)});
    };
    compare("mean_ap", &DetectionQuality::mean_ap, &DetectionReplicates::mean_ap);
    compare("nd_score", &DetectionQuality::nd_score, &DetectionReplicates::nd_score);
  }
  return out;
}

}  // namespace calib
