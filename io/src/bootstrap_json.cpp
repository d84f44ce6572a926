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

void AddDetectionIntervalsToJson(const DetectionIntervals& intervals, const DetectionReplicates* replicates,
                                 json* detection) {
  if (!detection->is_object()) throw Error(ErrorCode::kOther, "AddDetectionIntervalsToJson: not a detection member");
  (*detection)["intervals"] = {{"mean_ap", IntervalJson(intervals.mean_ap)},
                               {"nd_score", IntervalJson(intervals.nd_score)}};
  if (replicates == nullptr) return;
  const auto values = [](const std::vector<double>& v) {
    json out = json::array();
    for (double x : v) out.push_back(std::isnan(x) ? json(nullptr) : json(x));
    return out;
  };
  (*detection)["replicates"] = {{"mean_ap", values(replicates->mean_ap)}, {"nd_score", values(replicates->nd_score)}};
}

namespace {

json ComparisonJson(size_t a, size_t b, std::string_view metric, const std::optional<double>& difference,
                    const std::optional<Interval>& interval, const std::optional<double>& share_a_better,
                    const std::vector<std::string>& labels) {
  if (a >= labels.size() || b >= labels.size())
    throw Error(ErrorCode::kOther, "ComparisonsToJson: a comparison of an evaluation without a label");
  return {{"a", labels[a]},
          {"b", labels[b]},
          {"metric", std::string(metric)},
          {"difference", difference ? json(*difference) : json(nullptr)},
          {"interval", IntervalJson(interval)},
          {"share_a_better", share_a_better ? json(*share_a_better) : json(nullptr)}};
}

}  // namespace

json ComparisonsToJson(const std::vector<PairedComparison>& comparisons, const std::vector<std::string>& labels,
                       const std::vector<DetectionComparison>& detection) {
  json out = json::array();
  for (const PairedComparison& c : comparisons)
    out.push_back(ComparisonJson(c.a, c.b, kMetricNames[c.metric], c.difference, c.interval, c.share_a_better, labels));
  for (const DetectionComparison& c : detection)
    out.push_back(ComparisonJson(c.a, c.b, c.metric, c.values.difference, c.values.interval, c.values.share_a_better,
                                 labels));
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
