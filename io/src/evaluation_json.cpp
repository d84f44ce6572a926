#include "calib/io/evaluation_json.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "calib/version.hpp"

namespace calib::io {
namespace {

using nlohmann::json;

json Value(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json Values(const MetricValues& values) {
  json out = json::object();
  for (int m = 0; m < kNumMetrics; ++m) out[std::string(kMetricNames[m])] = Value(values[m]);
  return out;
}

json NumbersOrNull(const std::vector<double>& values) {
  json out = json::array();
  for (double v : values) out.push_back(std::isfinite(v) ? json(v) : json(nullptr));
  return out;
}

json Curves(const ClassResult& c) {
  json out = json::object();
  if (c.reliability) {
    out["reliability"] = {{"count", c.reliability->count},
                          {"mean_confidence", NumbersOrNull(c.reliability->mean_confidence)},
                          {"precision", NumbersOrNull(c.reliability->precision)},
                          {"mean_lq", NumbersOrNull(c.reliability->mean_lq)}};
  }
  if (!c.coverage.empty()) {
    json coverage = json::object();
    coverage["levels"] = c.coverage.front().levels;
    for (size_t k = 0; k < c.coverage.size(); ++k)
      coverage[std::string(kOutputNames[k])] = c.coverage[k].coverage;
    out["coverage"] = std::move(coverage);
  }
  return out;
}

// A curve point to 4 significant digits: enough to draw, a fifth of the text.
json Compact(double v) {
  if (!std::isfinite(v)) return nullptr;
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return std::strtod(text, nullptr);
}

// Reliability bins of all classes at one threshold, pooled by count: bin b's
// means are the count-weighted means of the classes' bin-b means, which are
// the means over every detection falling in bin b.
json PooledReliability(const ThresholdResult& t) {
  std::vector<std::int64_t> count;
  std::vector<double> confidence, precision;
  for (const ClassResult& c : t.classes) {
    if (!c.reliability) continue;
    const ReliabilityBins& r = *c.reliability;
    if (count.empty()) {
      count.assign(r.count.size(), 0);
      confidence.assign(r.count.size(), 0.0);
      precision.assign(r.count.size(), 0.0);
    }
    for (size_t b = 0; b < r.count.size() && b < count.size(); ++b) {
      if (r.count[b] <= 0) continue;
      count[b] += r.count[b];
      confidence[b] += static_cast<double>(r.count[b]) * r.mean_confidence[b];
      precision[b] += static_cast<double>(r.count[b]) * r.precision[b];
    }
  }
  json out = {{"count", count}, {"mean_confidence", json::array()}, {"precision", json::array()}};
  for (size_t b = 0; b < count.size(); ++b) {
    const double n = static_cast<double>(count[b]);
    out["mean_confidence"].push_back(count[b] > 0 ? Compact(confidence[b] / n) : json(nullptr));
    out["precision"].push_back(count[b] > 0 ? Compact(precision[b] / n) : json(nullptr));
  }
  return out;
}

// The centre's coverage (mean of x, y, z) over the true positives of all
// classes at one threshold; null without true positives or box data.
json PooledCentreCoverage(const ThresholdResult& t) {
  std::vector<double> sum;
  double weight = 0;
  for (const ClassResult& c : t.classes) {
    if (c.coverage.size() < 3 || c.n_true_positives <= 0) continue;
    const double n = static_cast<double>(c.n_true_positives);
    if (sum.empty()) sum.assign(c.coverage.front().coverage.size(), 0.0);
    for (size_t axis = 0; axis < 3; ++axis)
      for (size_t k = 0; k < sum.size() && k < c.coverage[axis].coverage.size(); ++k)
        sum[k] += n * c.coverage[axis].coverage[k] / 3.0;
    weight += n;
  }
  if (weight <= 0) return nullptr;
  json out = json::array();
  for (double v : sum) out.push_back(Compact(v / weight));
  return out;
}

// Null when the evaluation kept no curves.
json PooledCurves(const Evaluation& e) {
  const std::vector<double>* levels = nullptr;
  bool any = false;
  for (const auto& t : e.per_threshold)
    for (const ClassResult& c : t.classes) {
      any |= c.reliability.has_value() || !c.coverage.empty();
      if (!levels && !c.coverage.empty()) levels = &c.coverage.front().levels;
    }
  if (!any) return nullptr;
  json out = {{"reliability", json::array()}, {"coverage_levels", json::array()}, {"coverage_xyz", json::array()}};
  if (levels)
    for (double p : *levels) out["coverage_levels"].push_back(Compact(p));
  for (const auto& t : e.per_threshold) {
    out["reliability"].push_back(PooledReliability(t));
    out["coverage_xyz"].push_back(PooledCentreCoverage(t));
  }
  return out;
}

// What every evaluation JSON opens with: the schema, the label, the input.
json EvaluationHeader(const EvaluationContext& ctx) {
  json out;
  out["schema"] = "calib.evaluation";
  out["schema_version"] = 1;
  out["calib_version"] = std::string(Version());
  out["label"] = ctx.label;
  out["input"] = {{"path", ctx.path},
                  {"part", ctx.part},
                  {"calib_fraction", ctx.calib_fraction},
                  {"n_detections", ctx.n_detections}};
  if (!ctx.sha256.empty()) out["input"]["sha256"] = ctx.sha256;
  if (!ctx.source.is_null()) out["input"]["source"] = ctx.source;
  return out;
}

}  // namespace

json DetectionOnlyEvaluationToJson(const std::vector<std::string>& class_names, const EvaluationContext& ctx) {
  json out = EvaluationHeader(ctx);
  out["detection_only"] = true;
  out["class_names"] = class_names;
  return out;
}

json EvaluationToJson(const Evaluation& e, const std::vector<std::string>& class_names,
                      const EvaluationContext& ctx) {
  json out = EvaluationHeader(ctx);
  out["sources"] = {{"confidence", ctx.confidence_source}, {"variance", ctx.variance_source}};
  out["mca_variant"] = ctx.mca_variant;
  json thresholds = json::array();
  for (const auto& t : e.per_threshold) thresholds.push_back(t.threshold);
  out["thresholds"] = thresholds;
  out["metrics"] = Values(e.metrics);

  json per_threshold = json::array();
  for (const auto& t : e.per_threshold) {
    json row = {{"threshold", t.threshold},
                {"n_detections", t.n_detections},
                {"n_true_positives", t.n_true_positives},
                {"metrics", Values(t.metrics)}};
    json present_cls = json::array(), present_reg = json::array();
    for (size_t c = 0; c < t.classes.size(); ++c) {
      if (t.classes[c].n_detections > 0) present_cls.push_back(class_names[c]);
      if (t.classes[c].n_true_positives > 0) present_reg.push_back(class_names[c]);
    }
    row["classes_present"] = {{"classification", present_cls}, {"regression", present_reg}};
    per_threshold.push_back(std::move(row));
  }
  out["per_threshold"] = std::move(per_threshold);

  json per_class = json::object();
  json absent_cls = json::array(), absent_reg = json::array();
  for (size_t c = 0; c < class_names.size(); ++c) {
    json entry;
    entry["metrics"] = Values(e.class_means[c]);
    json rows = json::array();
    bool any_det = false, any_tp = false;
    for (const auto& t : e.per_threshold) {
      const ClassResult& cr = t.classes[c];
      any_det |= cr.n_detections > 0;
      any_tp |= cr.n_true_positives > 0;
      json row = {{"threshold", t.threshold},
                  {"n_detections", cr.n_detections},
                  {"n_true_positives", cr.n_true_positives},
                  {"metrics", Values(cr.metrics)}};
      if (ctx.curves == CurveDetail::kPerClass) {
        json curves = Curves(cr);
        if (!curves.empty()) row["curves"] = std::move(curves);
      }
      rows.push_back(std::move(row));
    }
    entry["per_threshold"] = std::move(rows);
    if (!any_det) absent_cls.push_back(class_names[c]);
    if (!any_tp) absent_reg.push_back(class_names[c]);
    per_class[class_names[c]] = std::move(entry);
  }
  out["per_class"] = std::move(per_class);
  if (json pooled = PooledCurves(e); !pooled.is_null()) out["pooled_curves"] = std::move(pooled);
  json absent_metrics = json::object();
  if (!ctx.regression_absent_reason.empty()) {
    for (int m = kNumClassificationMetrics; m < kNumMetrics; ++m)
      absent_metrics[std::string(kMetricNames[m])] = ctx.regression_absent_reason;
  }
  out["absent"] = {{"classes", {{"classification", absent_cls}, {"regression", absent_reg}}},
                   {"metrics", absent_metrics}};
  return out;
}

}  // namespace calib::io
