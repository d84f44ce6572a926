// The frame bootstrap's members of `calib evaluate --json` (DESIGN section
// 14): `intervals` beside `metrics` and in every `per_threshold` entry,
// `comparisons`, and the `bootstrap` record.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/bootstrap.hpp"
#include "calib/bootstrap_intervals.hpp"
#include "calib/evaluate_bootstrap.hpp"

namespace calib::io {

// Adds `intervals` ({metric: [lo, hi] or null}) beside `metrics` and in
// each per_threshold entry of `evaluation` (EvaluationToJson's document of
// the evaluation IntervalsOf took). With `replicates`, also `replicates`:
// every resample's headline and per-threshold figures ({metric: [B values,
// null where undefined]}), for checking calib against another
// implementation.
void AddIntervalsToJson(const EvaluationIntervals& intervals, const ReplicateFigures* replicates,
                        nlohmann::json* evaluation);

// [{a, b, metric, difference, interval, share_a_better}], a and b by
// labels[index] (index 0 the uncalibrated detector).
nlohmann::json ComparisonsToJson(const std::vector<PairedComparison>& comparisons,
                                 const std::vector<std::string>& labels);

struct BootstrapRecord {
  int replicates = 0;
  double confidence = 0.95;
  IntervalKind interval = IntervalKind::kPercentile;
  std::optional<std::uint64_t> seed;  // none: the resamples were given
  std::int64_t frames = 0;
};
// {replicates, confidence, interval, seed, unit: "sample", frames}; seed null and
// `resamples: "given"` where the resamples were given, not drawn.
nlohmann::json BootstrapRecordToJson(const BootstrapRecord& record);
BootstrapRecord BootstrapRecordOf(const EvaluateBootstrap& bootstrap);

}  // namespace calib::io
