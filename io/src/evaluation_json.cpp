#include "calib/io/evaluation_json.hpp"

#include <cmath>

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

}  // namespace

json EvaluationToJson(const Evaluation& e, const std::vector<std::string>& class_names,
                      const EvaluationContext& ctx) {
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
      json curves = Curves(cr);
      if (!curves.empty()) row["curves"] = std::move(curves);
      rows.push_back(std::move(row));
    }
    entry["per_threshold"] = std::move(rows);
    if (!any_det) absent_cls.push_back(class_names[c]);
    if (!any_tp) absent_reg.push_back(class_names[c]);
    per_class[class_names[c]] = std::move(entry);
  }
  out["per_class"] = std::move(per_class);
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
