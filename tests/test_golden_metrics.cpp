// Metric functions against golden values computed by the independent numpy /
// scipy / shapely reference (tests/golden/reference.py, make_golden.py).
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/metrics.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

const json& Cases() {
  static const json cases = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/metric_cases.json");
  return cases;
}

std::vector<double> Doubles(const json& a) {
  std::vector<double> out;
  for (const auto& v : a) out.push_back(v.is_null() ? NAN : v.get<double>());
  return out;
}

void CheckBins(const std::vector<double>& actual, const json& expected) {
  REQUIRE(actual.size() == expected.size());
  for (size_t b = 0; b < actual.size(); ++b) {
    std::optional<double> a;
    if (!std::isnan(actual[b])) a = actual[b];
    CHECK(test::Close(a, expected[b], 1e-12));
  }
}

}  // namespace

TEST_CASE("classification metrics match the reference", "[metrics][golden]") {
  for (const auto& c : Cases()["cases"]) {
    const std::string name = c["name"];
    DYNAMIC_SECTION(name) {
      const auto s = Doubles(c["s"]);
      const auto d = Doubles(c["center_dist"]);
      std::vector<std::uint8_t> y;
      for (const auto& v : c["y"]) y.push_back(static_cast<std::uint8_t>(v.get<int>()));
      const auto m = ComputeClassificationMetrics(s, y, d, ClassificationOptions{});
      const json& e = c["expected"];
      CHECK(test::Close(100.0 * m.dece, e["dece"]));
      CHECK(test::Close(100.0 * m.laece, e["laece"]));
      CHECK(test::Close(100.0 * m.laace, e["laace"]));
      CHECK(test::Close(m.nll, e["nll"]));
      CHECK(test::Close(m.brier, e["brier"]));
      const json& r = c["reliability"];
      REQUIRE(m.reliability.count.size() == r["count"].size());
      for (size_t b = 0; b < m.reliability.count.size(); ++b)
        CHECK(m.reliability.count[b] == r["count"][b].get<std::int64_t>());
      CheckBins(m.reliability.mean_confidence, r["mean_conf"]);
      CheckBins(m.reliability.precision, r["precision"]);
      CheckBins(m.reliability.mean_lq, r["mean_lq"]);
    }
  }
}

TEST_CASE("MCA and coverage match the reference", "[mca][golden]") {
  for (const auto& c : Cases()["mca_cases"]) {
    const std::string name = c["name"];
    DYNAMIC_SECTION(name) {
      const bool yaw = c["kind"] == "yaw";
      const auto gt = Doubles(c["gt"]), mu = Doubles(c["mu"]), var = Doubles(c["var"]);
      std::vector<double> r;
      for (size_t i = 0; i < gt.size(); ++i) r.push_back(StandardisedResidual(gt[i], mu[i], var[i], yaw));
      const json& e = c["expected"];
      const CoverageCurve design = ComputeCoverage(r, McaVariant::kDesign);
      CHECK(test::Close(100.0 * MiscalibrationArea(design, McaVariant::kDesign), e["mca"]));
      REQUIRE(design.coverage.size() == e["coverage"].size());
      for (size_t k = 0; k < design.coverage.size(); ++k)
        CHECK(test::Close(design.coverage[k], e["coverage"][k], 1e-12));
      const CoverageCurve toolbox = ComputeCoverage(r, McaVariant::kUncertaintyToolbox);
      // shapely computes polygon areas in floating point: 1e-9 relative.
      CHECK(test::Close(100.0 * MiscalibrationArea(toolbox, McaVariant::kUncertaintyToolbox),
                        e["mca_toolbox"], 1e-9));
    }
  }
}

TEST_CASE("KS_xyz matches scipy's kstest", "[ks][golden]") {
  for (const auto& c : Cases()["ks_cases"]) {
    const std::string name = c["name"];
    DYNAMIC_SECTION(name) {
      const auto rx = Doubles(c["rx"]), ry = Doubles(c["ry"]), rz = Doubles(c["rz"]);
      std::vector<double> m2;
      for (size_t i = 0; i < rx.size(); ++i) m2.push_back(rx[i] * rx[i] + ry[i] * ry[i] + rz[i] * rz[i]);
      CHECK(test::Close(100.0 * KsChiSquare(m2, 3.0), c["expected"]["ks"], 1e-9));
    }
  }
}
