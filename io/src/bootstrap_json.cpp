#include "calib/io/bootstrap_json.hpp"

#include <cmath>

#include "calib/error.hpp"

namespace calib::io {
namespace {

using nlohmann::json;

json IntervalJson(const std::optional<Interval>& interval) {
  return interval ? json::array({interval->lo, interval->hi}) : json(nullptr);
}

json IntervalsJson(const MetricIntervals& intervals) {
  json out = json::object();
  for (int m = 0; m < kNumMetrics; ++m) out[std::string(kMetricNames[m])] = IntervalJson(intervals[m]);
  return out;
}

template <typename Value>
json ReplicatesJson(int replicates, const Value& value) {
  json out = json::object();
  for (int m = 0; m < kNumMetrics; ++m) {
    json values = json::array();
    for (int r = 0; r < replicates; ++r) {
      const double v = value(r, m);
      values.push_back(std::isnan(v) ? json(nullptr) : json(v));
    }
    out[std::string(kMetricNames[m])] = std::move(values);
  }
  return out;
}

}  // namespace

void AddIntervalsToJson(const EvaluationIntervals& intervals, const ReplicateFigures* replicates,
                        json* evaluation) {
  json& per_threshold = (*evaluation)["per_threshold"];
  const size_t thresholds = intervals.per_threshold.size();
  if (!per_threshold.is_array() || per_threshold.size() != thresholds ||
      (replicates != nullptr && replicates->thresholds() != thresholds))
    throw Error(ErrorCode::kOther, "AddIntervalsToJson: the document is not of this evaluation");
  (*evaluation)["intervals"] = IntervalsJson(intervals.headline);
  for (size_t t = 0; t < thresholds; ++t) per_threshold[t]["intervals"] = IntervalsJson(intervals.per_threshold[t]);
  if (replicates == nullptr) return;
  const ReplicateFigures& reps = *replicates;
  json each = json::array();
  for (size_t t = 0; t < thresholds; ++t)
    each.push_back(ReplicatesJson(reps.replicates(), [&](int r, int m) { return reps.PerThreshold(r, t, m); }));
  (*evaluation)["replicates"] = {
      {"headline", ReplicatesJson(reps.replicates(), [&](int r, int m) { return reps.Headline(r, m); })},
      {"per_threshold", std::move(each)}};
}

json ComparisonsToJson(const std::vector<PairedComparison>& comparisons, const std::vector<std::string>& labels) {
  json out = json::array();
  for (const PairedComparison& c : comparisons) {
    if (c.a >= labels.size() || c.b >= labels.size())
      throw Error(ErrorCode::kOther, "ComparisonsToJson: a comparison of an evaluation without a label");
    out.push_back({{"a", labels[c.a]},
                   {"b", labels[c.b]},
                   {"metric", std::string(kMetricNames[c.metric])},
                   {"difference", c.difference ? json(*c.difference) : json(nullptr)},
                   {"interval", IntervalJson(c.interval)},
                   {"share_a_better", c.share_a_better ? json(*c.share_a_better) : json(nullptr)}});
  }
  return out;
}

json BootstrapRecordToJson(const BootstrapRecord& record) {
  json out = {{"replicates", record.replicates},
              {"confidence", record.confidence},
              {"interval", std::string(IntervalKindName(record.interval))},
              {"seed", record.seed ? json(*record.seed) : json(nullptr)},
              {"unit", "sample"},
              {"frames", record.frames}};
  if (!record.seed) out["resamples"] = "given";
  return out;
}

BootstrapRecord BootstrapRecordOf(const EvaluateBootstrap& bootstrap) {
  return {bootstrap.replicates(), bootstrap.confidence(), bootstrap.interval(), bootstrap.seed(), bootstrap.frames()};
}

}  // namespace calib::io
