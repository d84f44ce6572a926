// Percentile intervals of bootstrap replicates and the paired comparisons
// of DESIGN section 14 (docs/metrics.md, "Intervals").
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/bootstrap.hpp"
#include "calib/evaluate.hpp"

namespace calib {

struct Interval {
  double lo = 0, hi = 0;
};

// numpy.quantile(values, q) with its default method "linear" (Hyndman and
// Fan's 7th): the virtual index h = (n - 1) q between order statistics
// floor(h) and the next, interpolated as numpy's _lerp does (from the upper
// one when the fraction is 0.5 or more). `sorted` ascending, not empty, no
// NaN; 0 <= q <= 1.
double Quantile(std::span<const double> sorted, double q);

// The quantiles (1 - confidence) / 2 and (1 + confidence) / 2 of the
// replicates; nullopt when a replicate is NaN (undefined on a resample: no
// interval is better than one of the resamples that happen to define it).
std::optional<Interval> PercentileInterval(std::vector<double> replicates, double confidence);
// The interval of `kind` (BootstrapOptions) of the replicates of a figure
// whose value is `point`.
std::optional<Interval> BootstrapInterval(std::vector<double> replicates, double point, double confidence,
                                          IntervalKind kind);
std::string_view IntervalKindName(IntervalKind kind);  // "percentile", "basic"

using MetricIntervals = std::array<std::optional<Interval>, kNumMetrics>;

struct EvaluationIntervals {
  MetricIntervals headline;
  std::vector<MetricIntervals> per_threshold;
};

// The interval of every figure of `point` (nullopt where the figure itself
// is null) from its replicates.
EvaluationIntervals IntervalsOf(const Evaluation& point, const ReplicateFigures& replicates, double confidence,
                                IntervalKind kind = IntervalKind::kPercentile);

// Two evaluations of the same rows on the same resamples compared: a - b of
// a headline figure, the interval of the replicates' differences and the
// share of the resamples in which a is lower (better: every metric here is
// an error). Null members where a figure is null, or undefined on a
// resample.
struct PairedComparison {
  size_t a = 0, b = 0;  // the evaluations' indices
  int metric = 0;
  std::optional<double> difference;
  std::optional<Interval> interval;
  std::optional<double> share_a_better;
};

PairedComparison ComparePaired(size_t a, size_t b, const Evaluation& point_a, const Evaluation& point_b,
                               const ReplicateFigures& replicates_a, const ReplicateFigures& replicates_b,
                               int metric, double confidence, IntervalKind kind = IntervalKind::kPercentile);

// Which evaluations are compared, index 0 the uncalibrated detector and
// k + 1 artefacts[k]: each artefact against the detector, and each
// density-aware artefact against every given artefact of its naive method
// (maps.hpp `baseline`) of the same task, scope and threshold grid. A pair
// compares the metrics of its task only (the others are the detector's in
// both).
struct ComparedPair {
  size_t a = 0, b = 0;
  bool classification = true;
};
std::vector<ComparedPair> PairsToCompare(const std::vector<const Artefact*>& artefacts);

// Every pair of PairsToCompare compared on each metric of its task, in that
// order: points[k] and replicates[k] are evaluation k's (0 the detector).
std::vector<PairedComparison> CompareArtefacts(const std::vector<const Artefact*>& artefacts,
                                               const std::vector<const Evaluation*>& points,
                                               const std::vector<const ReplicateFigures*>& replicates,
                                               double confidence,
                                               IntervalKind kind = IntervalKind::kPercentile);

}  // namespace calib
