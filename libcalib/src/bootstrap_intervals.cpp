#include "calib/bootstrap_intervals.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "calib/error.hpp"

namespace calib {

double Quantile(std::span<const double> sorted, double q) {
  const size_t n = sorted.size();
  const double h = static_cast<double>(n - 1) * q;
  const double below = std::floor(h);
  // numpy clips the neighbours' indices to [0, n - 1].
  const auto lower = static_cast<size_t>(std::clamp(below, 0.0, static_cast<double>(n - 1)));
  const size_t upper = std::min(lower + 1, n - 1);
  const double fraction = h - below;
  const double a = sorted[lower], b = sorted[upper];
  const double difference = b - a;
  return fraction >= 0.5 ? b - difference * (1.0 - fraction) : a + difference * fraction;
}

std::optional<Interval> PercentileInterval(std::vector<double> replicates, double confidence) {
  if (replicates.empty()) return std::nullopt;
  for (double v : replicates)
    if (std::isnan(v)) return std::nullopt;
  std::sort(replicates.begin(), replicates.end());
  return Interval{Quantile(replicates, (1.0 - confidence) / 2.0), Quantile(replicates, (1.0 + confidence) / 2.0)};
}

std::optional<Interval> BootstrapInterval(std::vector<double> replicates, double point, double confidence,
                                          IntervalKind kind) {
  const std::optional<Interval> q = PercentileInterval(std::move(replicates), confidence);
  if (!q || kind == IntervalKind::kPercentile) return q;
  return Interval{2.0 * point - q->hi, 2.0 * point - q->lo};
}

std::string_view IntervalKindName(IntervalKind kind) {
  return kind == IntervalKind::kPercentile ? "percentile" : "basic";
}

namespace {

template <typename Value>
std::optional<Interval> IntervalOfReplicates(int replicates, const Value& value, double point, double confidence,
                                             IntervalKind kind) {
  std::vector<double> values(static_cast<size_t>(replicates));
  for (int r = 0; r < replicates; ++r) values[static_cast<size_t>(r)] = value(r);
  return BootstrapInterval(std::move(values), point, confidence, kind);
}

}  // namespace

EvaluationIntervals IntervalsOf(const Evaluation& point, const ReplicateFigures& replicates, double confidence,
                                IntervalKind kind) {
  if (replicates.thresholds() != point.per_threshold.size())
    throw Error(ErrorCode::kOther, "IntervalsOf: the replicates are of another grid");
  EvaluationIntervals out;
  for (int m = 0; m < kNumMetrics; ++m) {
    if (!point.metrics[m]) continue;
    out.headline[m] = IntervalOfReplicates(
        replicates.replicates(), [&](int r) { return replicates.Headline(r, m); }, *point.metrics[m], confidence,
        kind);
  }
  out.per_threshold.resize(point.per_threshold.size());
  for (size_t t = 0; t < point.per_threshold.size(); ++t) {
    for (int m = 0; m < kNumMetrics; ++m) {
      if (!point.per_threshold[t].metrics[m]) continue;
      out.per_threshold[t][m] = IntervalOfReplicates(
          replicates.replicates(), [&](int r) { return replicates.PerThreshold(r, t, m); },
          *point.per_threshold[t].metrics[m], confidence, kind);
    }
  }
  return out;
}

PairedComparison ComparePaired(size_t a, size_t b, const Evaluation& point_a, const Evaluation& point_b,
                               const ReplicateFigures& replicates_a, const ReplicateFigures& replicates_b,
                               int metric, double confidence, IntervalKind kind) {
  if (replicates_a.replicates() != replicates_b.replicates())
    throw Error(ErrorCode::kOther, "ComparePaired: the replicates are of other resamples");
  PairedComparison out;
  out.a = a;
  out.b = b;
  out.metric = metric;
  if (!point_a.metrics[metric] || !point_b.metrics[metric]) return out;
  out.difference = *point_a.metrics[metric] - *point_b.metrics[metric];
  const int replicates = replicates_a.replicates();
  std::vector<double> differences(static_cast<size_t>(replicates));
  int better = 0;
  for (int r = 0; r < replicates; ++r) {
    const double x = replicates_a.Headline(r, metric), y = replicates_b.Headline(r, metric);
    differences[static_cast<size_t>(r)] = x - y;
    better += x < y ? 1 : 0;
  }
  out.interval = BootstrapInterval(std::move(differences), *out.difference, confidence, kind);
  if (out.interval) out.share_a_better = static_cast<double>(better) / replicates;
  return out;
}

namespace {

bool SameGrid(const Artefact& x, const Artefact& y) {
  if (x.fits.size() != y.fits.size()) return false;
  for (const ThresholdFit& f : x.fits)
    if (y.FitAt(f.threshold) == nullptr) return false;
  return true;
}

}  // namespace

std::vector<ComparedPair> PairsToCompare(const std::vector<const Artefact*>& artefacts) {
  std::vector<ComparedPair> pairs;
  for (size_t k = 0; k < artefacts.size(); ++k)
    pairs.push_back({k + 1, 0, artefacts[k]->task() == Task::kClassification});
  for (size_t k = 0; k < artefacts.size(); ++k) {
    const Artefact& aware = *artefacts[k];
    if (!aware.DensityAware()) continue;
    const std::string_view baseline = aware.traits().baseline;
    for (size_t j = 0; j < artefacts.size(); ++j) {
      const Artefact& naive = *artefacts[j];
      if (naive.task() == aware.task() && naive.MethodName() == baseline && naive.scope == aware.scope &&
          SameGrid(naive, aware)) {
        pairs.push_back({k + 1, j + 1, aware.task() == Task::kClassification});
      }
    }
  }
  return pairs;
}

std::vector<PairedComparison> CompareArtefacts(const std::vector<const Artefact*>& artefacts,
                                               const std::vector<const Evaluation*>& points,
                                               const std::vector<const ReplicateFigures*>& replicates,
                                               double confidence, IntervalKind kind) {
  if (points.size() != artefacts.size() + 1 || replicates.size() != points.size())
    throw Error(ErrorCode::kOther, "CompareArtefacts: one evaluation a calibration, and the detector's first");
  std::vector<PairedComparison> out;
  for (const ComparedPair& p : PairsToCompare(artefacts)) {
    const int first = p.classification ? 0 : kNumClassificationMetrics;
    const int last = p.classification ? kNumClassificationMetrics : kNumMetrics;
    for (int m = first; m < last; ++m)
      out.push_back(ComparePaired(p.a, p.b, *points[p.a], *points[p.b], *replicates[p.a], *replicates[p.b], m,
                                  confidence, kind));
  }
  return out;
}

}  // namespace calib
