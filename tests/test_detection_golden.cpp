// Matching and detection quality against the nuScenes devkit's own figures
// (tests/golden/nuscenes, made by make_detection_golden.py).
#include <tbb/global_control.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "calib/detection_metrics.hpp"
#include "calib/matching.hpp"
#include "calib/nuscenes_benchmark.hpp"
#include "nuscenes_fixture.hpp"
#include "support.hpp"

using calib::nuscenes::DetectionClasses;
using calib::nuscenes::kDistances;
using calib::nuscenes::kTpErrorNames;
using nlohmann::json;

namespace {

bool Near(double actual, const json& expected) {
  if (expected.is_null()) return std::isnan(actual);
  return std::fabs(actual - expected.get<double>()) <= 1e-9;
}

std::string DistanceKey(double d) {
  char text[16];
  std::snprintf(text, sizeof text, "%.1f", d);
  return text;
}

void CheckSummary(const calib::DetectionQuality& q, const json& summary) {
  const auto& classes = DetectionClasses();
  for (size_t c = 0; c < classes.size(); ++c) {
    const std::string name(classes[c].name);
    INFO(name);
    for (size_t t = 0; t < kDistances.size(); ++t) {
      INFO("AP at " << kDistances[t]);
      CHECK(Near(q.label_aps[c][t], summary["label_aps"][name][DistanceKey(kDistances[t])]));
    }
    CHECK(Near(q.mean_dist_aps[c], summary["mean_dist_aps"][name]));
    for (size_t e = 0; e < kTpErrorNames.size(); ++e) {
      const std::string error(kTpErrorNames[e]);
      INFO(error << " = " << q.label_tp_errors[c][e] << " against " << summary["label_tp_errors"][name][error]);
      CHECK(Near(q.label_tp_errors[c][e], summary["label_tp_errors"][name][error]));
    }
  }
  for (size_t e = 0; e < kTpErrorNames.size(); ++e) {
    const std::string error(kTpErrorNames[e]);
    INFO(error);
    CHECK(Near(q.tp_errors[e], summary["tp_errors"][error]));
    CHECK(Near(q.tp_scores[e], summary["tp_scores"][error]));
  }
  CHECK(Near(q.mean_ap, summary["mean_ap"]));
  CHECK(Near(q.nd_score, summary["nd_score"]));
}

}  // namespace

TEST_CASE("matching equals the devkit's at every threshold", "[detection][golden]") {
  for (const std::string& name : calib::test::NuScenesScenarios()) {
    INFO("scenario " << name);
    const auto f = calib::test::LoadNuScenesFixture(name);
    const auto& raw = f.raw;
    const auto classes = calib::BenchmarkClassOfLabels(raw.class_names, name);
    const auto kept = calib::RowsEvaluated(raw.predictions, classes, f.class_range);
    const auto gt_kept = calib::RowsEvaluated(raw.ground_truth, classes, f.class_range, &raw.ground_truth.num_pts);

    std::vector<bool> pred_kept(static_cast<size_t>(raw.predictions.size()), false);
    for (auto i : kept) pred_kept[static_cast<size_t>(i)] = true;
    std::vector<bool> gt_was_kept(static_cast<size_t>(raw.ground_truth.size()), false);
    for (auto i : gt_kept) gt_was_kept[static_cast<size_t>(i)] = true;
    const json& expected_pred = f.expected["predictions"];
    const json& expected_gt = f.expected["ground_truth"];
    REQUIRE(expected_pred.size() == pred_kept.size());
    REQUIRE(expected_gt.size() == gt_was_kept.size());
    for (size_t i = 0; i < gt_was_kept.size(); ++i) {
      INFO("ground truth " << i);
      CHECK(gt_was_kept[i] == expected_gt[i]["kept"].get<bool>());
    }

    const calib::BoxSet pred = calib::TakeRows(static_cast<const calib::BoxSet&>(raw.predictions), kept);
    Eigen::ArrayXd score(pred.size());
    for (Eigen::Index k = 0; k < pred.size(); ++k) score(k) = raw.predictions.score(kept[static_cast<size_t>(k)]);
    const calib::BoxSet gt = calib::TakeRows(static_cast<const calib::BoxSet&>(raw.ground_truth), gt_kept);
    const calib::MatchIndex index(pred, score, gt, static_cast<int>(raw.class_names.size()));
    const auto matches = index.Match(kDistances);

    std::vector<Eigen::Index> position(pred_kept.size(), -1);
    for (size_t k = 0; k < kept.size(); ++k) position[static_cast<size_t>(kept[k])] = static_cast<Eigen::Index>(k);
    int compared = 0;
    for (size_t i = 0; i < pred_kept.size(); ++i) {
      const json& e = expected_pred[i];
      INFO("prediction " << i << " (" << e["sample_token"] << " #" << e["index"] << ")");
      REQUIRE(e["sample_token"] == f.pred_key[i].first);
      CHECK(pred_kept[i] == e["kept"].get<bool>());
      for (size_t t = 0; t < kDistances.size(); ++t) {
        INFO("threshold " << kDistances[t]);
        const json& m = e["match"][DistanceKey(kDistances[t])];
        const Eigen::Index k = position[i];
        const Eigen::Index g = k < 0 ? -1 : matches[t].gt_row(k);
        REQUIRE((g >= 0) == !m.is_null());
        if (g < 0) continue;
        const auto& key = f.gt_key[static_cast<size_t>(gt_kept[static_cast<size_t>(g)])];
        CHECK(key.first == e["sample_token"].get<std::string>());
        CHECK(key.second == m["gt_index"].get<int>());
        CHECK(Near(matches[t].distance(k), m["distance"]));
        ++compared;
      }
    }
    INFO(compared << " matches compared");
    CHECK((compared > 0 || name == "missing_classes"));
  }
}

TEST_CASE("AP, TP errors, mAP and NDS equal the devkit's to 1e-9", "[detection][golden]") {
  for (const std::string& name : calib::test::NuScenesScenarios()) {
    INFO("scenario " << name);
    const auto f = calib::test::LoadNuScenesFixture(name);
    const calib::DetectionQuality q = calib::EvaluateRawDetectionQuality(f.raw, f.class_range);
    CheckSummary(q, f.expected["metrics_summary"]);
  }
}

TEST_CASE("detection quality is the same at any thread count and any class order", "[detection]") {
  auto f = calib::test::LoadNuScenesFixture("random_large");
  const calib::DetectionQuality many = calib::EvaluateRawDetectionQuality(f.raw);
  calib::DetectionQuality one;
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    one = calib::EvaluateRawDetectionQuality(f.raw);
  }
  CHECK(one.label_aps == many.label_aps);
  CHECK(std::memcmp(&one.label_tp_errors, &many.label_tp_errors, sizeof one.label_tp_errors) == 0);
  CHECK(one.nd_score == many.nd_score);
  // The class list in another order (labels renumbered): the same figures.
  auto& names = f.raw.class_names;
  std::reverse(names.begin(), names.end());
  for (auto* labels : {&f.raw.predictions.label, &f.raw.ground_truth.label})
    for (auto& l : *labels) l = 9 - l;
  const calib::DetectionQuality reordered = calib::EvaluateRawDetectionQuality(f.raw);
  CHECK(reordered.label_aps == many.label_aps);
  CHECK(reordered.nd_score == many.nd_score);
}
