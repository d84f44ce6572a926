// The frame bootstrap against its numpy reference (tests/golden/bootstrap/):
// fed the reference's resamples, calib's figure on every resample, its
// percentile intervals and its paired comparisons equal the reference's,
// which resamples the rows literally and computes DESIGN section 5's
// metrics on them.
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/bootstrap.hpp"
#include "calib/bootstrap_intervals.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/split.hpp"
#include "support.hpp"

using nlohmann::json;
using namespace calib;

namespace {

const std::string kDir = std::string(CALIB_GOLDEN_DIR) + "/../bootstrap";

// Replicate figures agree to 1e-12 (absolute: they are percentages of order
// 1 to 100, NLL and Brier below 1), or are both undefined.
void CheckFigure(double actual, const json& expected, const std::string& where) {
  INFO(where << ": calib " << actual << ", reference " << expected);
  if (expected.is_null()) {
    CHECK(std::isnan(actual));
  } else {
    CHECK(std::abs(actual - expected.get<double>()) <= 1e-12);
  }
}

void CheckInterval(const std::optional<Interval>& actual, const json& expected, const std::string& where) {
  INFO(where << ": reference " << expected);
  if (expected.is_null()) {
    CHECK(!actual.has_value());
    return;
  }
  REQUIRE(actual.has_value());
  CHECK(std::abs(actual->lo - expected[0].get<double>()) <= 1e-12);
  CHECK(std::abs(actual->hi - expected[1].get<double>()) <= 1e-12);
}

McaVariant VariantNamed(const std::string& name) {
  return name == "design" ? McaVariant::kDesign : McaVariant::kUncertaintyToolbox;
}

struct Evaluated {
  Evaluation point;
  ReplicateFigures replicates;
};

void CheckEvaluation(const Evaluated& e, const json& expected, const std::vector<double>& grid,
                     double confidence) {
  const std::string label = expected["label"];
  const json& reps = expected["replicates"];
  REQUIRE(e.replicates.replicates() == static_cast<int>(reps["headline"].size()));
  for (int r = 0; r < e.replicates.replicates(); ++r) {
    for (int m = 0; m < kNumMetrics; ++m) {
      const std::string metric(kMetricNames[m]);
      CheckFigure(e.replicates.Headline(r, m), reps["headline"][r][m], label + " resample " + std::to_string(r) + " " + metric);
      for (size_t t = 0; t < grid.size(); ++t) {
        CheckFigure(e.replicates.PerThreshold(r, t, m), reps["per_threshold"][r][t][m],
                    label + " resample " + std::to_string(r) + " threshold " + std::to_string(grid[t]) + " " + metric);
      }
    }
  }
  // The reference's point figures are calib's (another check of both).
  for (int m = 0; m < kNumMetrics; ++m) {
    const json& p = expected["point"]["headline"][m];
    CHECK(calib::test::Close(e.point.metrics[m], p, 1e-12));
  }
  const EvaluationIntervals intervals = IntervalsOf(e.point, e.replicates, confidence);
  for (int m = 0; m < kNumMetrics; ++m) {
    const std::string metric(kMetricNames[m]);
    CheckInterval(intervals.headline[m], expected["intervals"]["headline"][m], label + " interval " + metric);
    for (size_t t = 0; t < grid.size(); ++t) {
      CheckInterval(intervals.per_threshold[t][m], expected["intervals"]["per_threshold"][t][m],
                    label + " interval at " + std::to_string(grid[t]) + " " + metric);
    }
  }
}

}  // namespace

TEST_CASE("bootstrap replicates, intervals and comparisons equal the numpy reference's",
          "[bootstrap][golden]") {
  const json golden = calib::test::LoadJson(kDir + "/bootstrap_cases.json");
  const std::string path = kDir + "/" + golden["file"].get<std::string>();
  for (const json& c : golden["cases"]) {
    DYNAMIC_SECTION(c["name"].get<std::string>()) {
      const Detections d = io::ReadDetections(path);
      const Part part = c["part"] == "test" ? Part::kTest : c["part"] == "calib" ? Part::kCalib : Part::kAll;
      const auto rows = SelectPart(d.sample, part, c["calib_fraction"].get<double>());
      const FrameIndex frames = IndexFrames(d.sample, rows);
      REQUIRE(frames.sample == c["frames"].get<std::vector<std::int64_t>>());
      const Resamples resamples =
          Resamples::FromDraws(frames.size(), c["resamples"].get<std::vector<std::vector<std::int64_t>>>(), "test");
      const std::vector<double> grid = c["thresholds"].get<std::vector<double>>();
      const double confidence = c["confidence"].get<double>();
      EvaluationOptions options;
      options.mca_variant = VariantNamed(c["mca_variant"]);
      options.keep_curves = false;
      const EvaluationInput input = MakeEvaluationInput(d, rows);
      const EvaluationRows evaluated{d, path, rows};

      std::vector<Evaluated> all(c["evaluations"].size());
      std::vector<Artefact> artefacts;
      for (const json& e : c["evaluations"])
        if (!e["artefact"].is_null()) artefacts.push_back(io::ReadArtefact(kDir + "/" + e["artefact"].get<std::string>()));
      REQUIRE(c["evaluations"][0]["artefact"].is_null());
      GridBootstrap own{frames, resamples, nullptr, &all[0].replicates};
      all[0].point = EvaluateOnGrid(input, evaluated, nullptr, "", grid, options, nullptr, &own);
      for (size_t k = 0; k < artefacts.size(); ++k) {
        GridBootstrap with{frames, resamples, &all[0].replicates, &all[k + 1].replicates};
        all[k + 1].point = EvaluateOnGrid(input, evaluated, &artefacts[k], "artefact", grid, options, &all[0].point, &with);
      }
      for (size_t k = 0; k < all.size(); ++k) CheckEvaluation(all[k], c["evaluations"][k], grid, confidence);

      // The pairs calib compares are the reference's, with its figures.
      std::vector<const Artefact*> given;
      for (const Artefact& a : artefacts) given.push_back(&a);
      std::vector<const Evaluation*> points;
      std::vector<const ReplicateFigures*> replicates;
      for (const Evaluated& e : all) {
        points.push_back(&e.point);
        replicates.push_back(&e.replicates);
      }
      const std::vector<PairedComparison> comparisons = CompareArtefacts(given, points, replicates, confidence);
      REQUIRE(comparisons.size() == c["comparisons"].size());
      for (size_t k = 0; k < comparisons.size(); ++k) {
        const PairedComparison& got = comparisons[k];
        const json& want = c["comparisons"][k];
        const std::string where = want["a"].get<std::string>() + " - " + want["b"].get<std::string>() + " " +
                                  want["metric"].get<std::string>();
        CHECK(c["evaluations"][got.a]["label"] == want["a"]);
        CHECK(c["evaluations"][got.b]["label"] == want["b"]);
        CHECK(std::string(kMetricNames[got.metric]) == want["metric"]);
        CHECK(calib::test::Close(got.difference, want["difference"], 1e-12));
        CheckInterval(got.interval, want["interval"], where);
        INFO(where);
        if (want["share_a_better"].is_null()) {
          CHECK(!got.share_a_better);
        } else {
          REQUIRE(got.share_a_better);
          CHECK(*got.share_a_better == want["share_a_better"].get<double>());
        }
      }
    }
  }
}

TEST_CASE("Quantile is numpy's default linear quantile, to the bit", "[bootstrap][golden]") {
  const json golden = calib::test::LoadJson(kDir + "/bootstrap_cases.json");
  for (const json& c : golden["quantile_cases"]) {
    const std::vector<double> sorted = c["sorted"].get<std::vector<double>>();
    for (size_t k = 0; k < c["q"].size(); ++k) {
      const double q = c["q"][k], expected = c["expected"][k];
      INFO(c["name"].get<std::string>() << " q " << q);
      CHECK(Quantile(sorted, q) == expected);
    }
  }
}
