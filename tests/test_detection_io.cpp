// The readers of raw predictions (nuScenes JSON, HDF5 calib.predictions),
// calib match and the detection member of calib evaluate, against the
// devkit's figures (tests/golden/nuscenes).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>

#include "calib/detection_metrics.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/matching.hpp"
#include "calib/nuscenes_benchmark.hpp"
#include "nuscenes_fixture.hpp"
#include "support.hpp"

using nlohmann::json;

namespace {

std::filesystem::path Fixture(const std::string& name, const char* kind) {
  return calib::test::NuScenesFixtureDir() / (name + "." + kind + ".json");
}

bool Near(double actual, const json& expected) {
  if (expected.is_null()) return std::isnan(actual);
  return std::fabs(actual - expected.get<double>()) <= 1e-9;
}

bool NearJson(const json& actual, const json& expected) {
  if (expected.is_null()) return actual.is_null();
  return actual.is_number() && std::fabs(actual.get<double>() - expected.get<double>()) <= 1e-9;
}

void CheckSummaryJson(const json& actual, const json& expected) {
  CHECK(NearJson(actual["mean_ap"], expected["mean_ap"]));
  CHECK(NearJson(actual["nd_score"], expected["nd_score"]));
  for (const char* member : {"label_aps", "label_tp_errors"}) {
    for (const auto& [name, inner] : expected[member].items()) {
      for (const auto& [key, value] : inner.items()) {
        INFO(member << " " << name << " " << key);
        CHECK(NearJson(actual[member][name][key], value));
      }
    }
  }
  for (const char* member : {"mean_dist_aps", "tp_errors", "tp_scores"}) {
    for (const auto& [key, value] : expected[member].items()) {
      INFO(member << " " << key);
      CHECK(NearJson(actual[member][key], value));
    }
  }
}

// Section 3 rows and the truth of two matched files are the same bits.
void CheckSameMatch(const calib::MatchedDetections& a, const calib::MatchedDetections& b) {
  const auto& x = a.detections;
  const auto& y = b.detections;
  REQUIRE(x.size() == y.size());
  CHECK((x.sample == y.sample).all());
  CHECK((x.label == y.label).all());
  CHECK(std::memcmp(x.logit.data(), y.logit.data(), sizeof(double) * static_cast<size_t>(x.size())) == 0);
  CHECK((x.matched == y.matched).all());
  CHECK(x.center_dist.isNaN().cast<int>().sum() == y.center_dist.isNaN().cast<int>().sum());
  CHECK((x.center_dist.isNaN() || x.center_dist == y.center_dist).all());
  CHECK((*x.mean == *y.mean).all());
  CHECK((x.gt->isNaN() == y.gt->isNaN()).all());
  CHECK((*x.ego_dist == *y.ego_dist).all());
  CHECK((*x.prediction_index == *y.prediction_index).all());
  CHECK((a.truth.score == b.truth.score).all());
  CHECK((a.truth.attribute == b.truth.attribute).all());
  CHECK((a.truth.ground_truth.box == b.truth.ground_truth.box).all());
}

}  // namespace

TEST_CASE("the nuScenes JSON reader and calib match equal the devkit", "[detection][match]") {
  for (const std::string& name : calib::test::NuScenesScenarios()) {
    INFO("scenario " << name);
    const auto f = calib::test::LoadNuScenesFixture(name);
    const calib::RawDetections raw = calib::io::ReadNuScenesJson(Fixture(name, "results"), Fixture(name, "gt"));
    REQUIRE(raw.predictions.size() == f.raw.predictions.size());
    calib::MatchOptions options;
    options.class_range = f.class_range;
    const calib::MatchedDetections m = calib::MatchToDetections(raw, options, name);
    const json& expected = f.expected["predictions"];
    // Every kept prediction is a row, in input order; its match at 2 m is the devkit's.
    Eigen::Index kept = 0;
    for (const auto& e : expected) kept += e["kept"].get<bool>();
    REQUIRE(m.detections.size() == kept);
    for (Eigen::Index k = 0; k < m.detections.size(); ++k) {
      const auto i = static_cast<size_t>((*m.detections.prediction_index)(k));
      INFO("prediction " << i);
      CHECK(expected[i]["kept"].get<bool>());
      const json& match = expected[i]["match"]["2.0"];
      REQUIRE((m.detections.matched(k) == 1) == !match.is_null());
      if (match.is_null()) continue;
      CHECK(Near(m.detections.center_dist(k), match["distance"]));
    }
    // Detection quality of the matched rows (what calib evaluate measures).
    std::string absent;
    std::vector<Eigen::Index> rows(static_cast<size_t>(m.detections.size()));
    for (size_t k = 0; k < rows.size(); ++k) rows[k] = static_cast<Eigen::Index>(k);
    const auto in = calib::MakeDetectionInput(m.detections, m.truth, rows, calib::Part::kAll, 0.4, name, &absent);
    REQUIRE(in);
    const calib::DetectionQuality q =
        calib::EvaluateDetectionQuality(in->predictions, in->measured_score, in->ground_truth, in->class_names);
    const json& summary = f.expected["metrics_summary"];
    CHECK(Near(q.mean_ap, summary["mean_ap"]));
    CHECK(Near(q.nd_score, summary["nd_score"]));
  }
}

TEST_CASE("the HDF5 and JSON forms of the same boxes give the same detections file", "[detection][match]") {
  const auto dir = calib::test::TempDir("match_forms");
  for (const std::string name : {"random_medium", "zero_scores_quaternions", "missing_velocity_attribute"}) {
    INFO(name);
    const calib::RawDetections raw = calib::io::ReadNuScenesJson(Fixture(name, "results"), Fixture(name, "gt"));
    const auto h5 = dir / (name + ".h5");
    calib::io::WritePredictionsFile(h5, raw);
    const calib::io::RawFile back = calib::io::ReadPredictionsFile(h5);
    REQUIRE(back.has_ground_truth);
    const auto a = calib::MatchToDetections(raw, {}, name);
    const auto b = calib::MatchToDetections(back.raw, {}, h5.string());
    CheckSameMatch(a, b);
    // And through the command line: the two detections files hold the same datasets.
    const auto out_json = dir / (name + ".from_json.h5"), out_h5 = dir / (name + ".from_h5.h5");
    const auto r1 = calib::test::RunCalib("match --pred '" + Fixture(name, "results").string() + "' --gt '" +
                                          Fixture(name, "gt").string() + "' --out '" + out_json.string() + "'");
    INFO(r1.output);
    REQUIRE(r1.exit_status == 0);
    CHECK(r1.output.find("wrote " + out_json.string()) != std::string::npos);
    // --quiet: the same file, and nothing on the terminal.
    const auto r2 = calib::test::RunCalib("match --quiet --pred '" + h5.string() + "' --out '" + out_h5.string() + "'");
    INFO(r2.output);
    REQUIRE(r2.exit_status == 0);
    CHECK(r2.output.empty());
    const auto e1 = calib::test::RunCalib("evaluate --data '" + out_json.string() + "' --json - --no-curves");
    const auto e2 = calib::test::RunCalib("evaluate --data '" + out_h5.string() + "' --json - --no-curves");
    REQUIRE(e1.exit_status == 0);
    REQUIRE(e2.exit_status == 0);
    const json j1 = json::parse(e1.output), j2 = json::parse(e2.output);
    CHECK(j1["metrics"] == j2["metrics"]);
    CHECK(j1["detection"] == j2["detection"]);
    CHECK(calib::test::RunCalib("validate '" + out_h5.string() + "'").exit_status == 0);
  }
}

TEST_CASE("calib evaluate reports the devkit's detection figures", "[detection][match][cli]") {
  const auto dir = calib::test::TempDir("evaluate_detection");
  for (const std::string name : {"random_large", "barrier_cone", "class_range"}) {
    INFO(name);
    const auto f = calib::test::LoadNuScenesFixture(name);
    const auto out = dir / (name + ".h5");
    REQUIRE(calib::test::RunCalib("match --pred '" + Fixture(name, "results").string() + "' --gt '" +
                                  Fixture(name, "gt").string() + "' --out '" + out.string() + "'")
                .exit_status == 0);
    const auto r = calib::test::RunCalib("evaluate --data '" + out.string() + "' --json - --no-curves");
    INFO(r.output.substr(0, 2000));
    REQUIRE(r.exit_status == 0);
    const json j = json::parse(r.output);
    REQUIRE(j.contains("detection"));
    CHECK(j["detection"]["score"] == "score");
    CheckSummaryJson(j["detection"], f.expected["metrics_summary"]);
    // The terminal shows the figures too.
    const auto t = calib::test::RunCalib("evaluate --data '" + out.string() + "'");
    CHECK(t.output.find("detection quality") != std::string::npos);
    CHECK(t.output.find("NDS") != std::string::npos);
  }
}

TEST_CASE("synth --raw writes both forms of the same boxes and leaves the detections files as they were",
          "[detection][match][cli]") {
  const auto with = calib::test::TempDir("synth_raw"), without = calib::test::TempDir("synth_plain");
  const std::string common = " --samples 120 --shift-samples 30 --seed 5";
  const auto r = calib::test::RunCalib("synth --out '" + with.string() + "'" + common + " --raw --raw-json");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  REQUIRE(calib::test::RunCalib("synth --out '" + without.string() + "'" + common).exit_status == 0);
  for (const char* file : {"val.h5", "shift/fog-2.h5"}) {
    INFO(file);
    CHECK(calib::test::RunCalib("validate '" + (with / file).string() + "'").exit_status == 0);
    std::ifstream a(with / file, std::ios::binary), b(without / file, std::ios::binary);
    const std::string x((std::istreambuf_iterator<char>(a)), {}), y((std::istreambuf_iterator<char>(b)), {});
    CHECK(x == y);
  }
  for (const std::string split : {"val", "shift/snow-3"}) {
    INFO(split);
    const auto base = with / "raw" / split;
    const calib::RawDetections json = calib::io::ReadNuScenesJson(base.string() + ".results.json", base.string() + ".gt.json");
    const calib::io::RawFile h5 = calib::io::ReadPredictionsFile(base.string() + ".h5");
    REQUIRE(h5.has_ground_truth);
    const auto a = calib::MatchToDetections(json, {}, "json");
    const auto b = calib::MatchToDetections(h5.raw, {}, "h5");
    CheckSameMatch(a, b);
    CHECK((*a.detections.var == *b.detections.var).all());
    CHECK((*a.detections.density == *b.detections.density).all());
    // Misses, ranges and points: not every object is found, some boxes are dropped.
    CHECK(a.detections.size() < json.predictions.size());
    CHECK(a.truth.ground_truth.size() < json.ground_truth.size());
    CHECK((a.detections.matched == 0).any());
  }
}

TEST_CASE("calib evaluate --artefact re-ranks by the artefact's scores for detection quality",
          "[detection][match][cli]") {
  const auto dir = calib::test::TempDir("evaluate_detection_artefact");
  const auto m = dir / "m.h5";
  REQUIRE(calib::test::RunCalib("match --pred '" + Fixture("random_large", "results").string() + "' --gt '" +
                                Fixture("random_large", "gt").string() + "' --out '" + m.string() + "'")
              .exit_status == 0);
  const auto ts = dir / "ts.json", hb = dir / "hb.json";
  for (const auto& [method, out] : {std::pair{"TS", ts}, std::pair{"HB", hb}}) {
    const auto r = calib::test::RunCalib("fit --data '" + m.string() + "' --task cls --method " + method +
                                         " --scope global --thresholds 0.1,0.3 --out '" + out.string() + "'");
    INFO(r.output);
    REQUIRE(r.exit_status == 0);
  }
  const auto r = calib::test::RunCalib("evaluate --data '" + m.string() + "' --artefact '" + ts.string() +
                                       "' --artefact '" + hb.string() + "' --json - --no-curves");
  INFO(r.output.substr(0, 3000));
  REQUIRE(r.exit_status == 0);
  const json j = json::parse(r.output);
  REQUIRE(j["results"].size() == 3);
  const json& detector = j["results"][0]["detection"];
  const json& scaled = j["results"][1]["detection"];
  const json& binned = j["results"][2]["detection"];
  CHECK(detector["score"] == "score");
  CHECK(scaled["score"].get<std::string>().find("at threshold 0.1") != std::string::npos);
  // Temperature scaling keeps the order of the scores, so the APs; the TP
  // errors are interpolated at the curve's confidences (the devkit's
  // accumulate), so NDS moves a little with the scores' values.
  CHECK(std::fabs(scaled["mean_ap"].get<double>() - detector["mean_ap"].get<double>()) <= 1e-12);
  CHECK(std::fabs(scaled["nd_score"].get<double>() - detector["nd_score"].get<double>()) <= 1e-3);
  // Histogram binning ties the scores within a bin: the ranking, so mAP, changes.
  CHECK(binned["mean_ap"].get<double>() != detector["mean_ap"].get<double>());
  // The calibration figures' labels stay the detector's (matched at 2 m).
  CHECK(j["results"][1]["per_threshold"][0]["n_true_positives"] == j["results"][0]["per_threshold"][0]["n_true_positives"]);
  // --detection-fit picks another threshold's map; one the artefact has not is a usage error.
  const auto other = calib::test::RunCalib("evaluate --data '" + m.string() + "' --artefact '" + hb.string() +
                                           "' --detection-fit 0.3 --json - --no-curves");
  REQUIRE(other.exit_status == 0);
  CHECK(json::parse(other.output)["detection"]["score"].get<std::string>().find("at threshold 0.3") != std::string::npos);
  const auto bad = calib::test::RunCalib("evaluate --data '" + m.string() + "' --artefact '" + hb.string() +
                                         "' --detection-fit 0.2");
  CHECK(bad.exit_status == 2);
  CHECK(bad.output.find("--detection-fit") != std::string::npos);
}

TEST_CASE("calib evaluate --detection-only reports the devkit's figures and nothing else",
          "[detection][match][cli]") {
  const auto dir = calib::test::TempDir("evaluate_detection_only");
  const auto f = calib::test::LoadNuScenesFixture("barrier_cone");
  const std::string raw = "--data '" + Fixture("barrier_cone", "results").string() + "' --gt '" +
                          Fixture("barrier_cone", "gt").string() + "'";
  // From the raw JSON forms (matched on the fly) and from a matched file.
  const auto m = dir / "m.h5";
  REQUIRE(calib::test::RunCalib("match --pred '" + Fixture("barrier_cone", "results").string() + "' --gt '" +
                                Fixture("barrier_cone", "gt").string() + "' --out '" + m.string() + "'")
              .exit_status == 0);
  for (const std::string& data : {raw, "--data '" + m.string() + "'"}) {
    INFO(data);
    const auto only = calib::test::RunCalib("evaluate " + data + " --detection-only --json -");
    INFO(only.output.substr(0, 2000));
    REQUIRE(only.exit_status == 0);
    const json j = json::parse(only.output);
    CHECK(j["schema"] == "calib.evaluation");
    CHECK(j["detection_only"] == true);
    CHECK(!j.contains("metrics"));
    CHECK(!j.contains("per_threshold"));
    CheckSummaryJson(j["detection"], f.expected["metrics_summary"]);
    // The same member as the full evaluation's, to the bit.
    const auto full = calib::test::RunCalib("evaluate " + data + " --json - --no-curves");
    REQUIRE(full.exit_status == 0);
    CHECK(json::parse(full.output)["detection"] == j["detection"]);
    const auto text = calib::test::RunCalib("evaluate " + data + " --detection-only");
    CHECK(text.exit_status == 0);
    CHECK(text.output.find("detection quality only") != std::string::npos);
    CHECK(text.output.find("NDS") != std::string::npos);
    CHECK(text.output.find("D-ECE") == std::string::npos);
  }
  // Flags that shape only calibration figures, and an input without ground
  // truth: usage errors naming the flag, nothing written.
  const auto plain = dir / "plain";
  REQUIRE(calib::test::RunCalib("synth --out '" + plain.string() + "' --samples 60 --no-shift").exit_status == 0);
  const auto out = dir / "out.json";
  const std::vector<std::pair<std::string, std::string>> refused = {
      {raw + " --thresholds 0.3", "--thresholds does not apply with --detection-only"},
      {raw + " --mca-variant design", "--mca-variant does not apply with --detection-only"},
      {raw + " --no-curves", "--no-curves does not apply with --detection-only"},
      {raw + " --bootstrap 10", "--bootstrap does not apply with --detection-only"},
      {"--data '" + (plain / "val.h5").string() + "'", "gives no detection quality"},
  };
  for (const auto& [args, fragment] : refused) {
    INFO(args);
    const auto r = calib::test::RunCalib("evaluate " + args + " --detection-only --json '" + out.string() + "'");
    INFO(r.output);
    CHECK(r.exit_status == 2);
    CHECK(r.output.find(fragment) != std::string::npos);
    CHECK(!std::filesystem::exists(out));
  }
}
