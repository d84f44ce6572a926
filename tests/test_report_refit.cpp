// calib report on results of calib sweep --refit-bootstrap: each figure with
// the half-width of its refits' interval beside the bootstrap's, on
// hand-made results whose half-widths are worked out by hand; a malformed
// refit_spread is refused naming the file and member.
#include <catch2/catch.hpp>

#include "calib/error.hpp"
#include "report/rank.hpp"
#include "report/tables.hpp"

using namespace calib::report;
using nlohmann::json;

namespace {

json Spread(json dece_interval) {
  return {{"replicates", 20},
          {"seed", 0},
          {"confidence", 0.9},
          {"interval", "percentile"},
          {"figures", {{"dece", {{"mean", 7.0}, {"sd", 0.1}, {"interval", std::move(dece_interval)}}},
                       {"laece", nullptr}}}};
}

json Doc(const std::string& id, const std::string& method, double dece, const json& spread) {
  json j = {{"schema", "calib.evaluation"}, {"label", id}, {"split", "val-test"}, {"thresholds", {0.1}},
            {"metrics", {{"dece", dece}, {"laece", 3.0}}},
            {"intervals", {{"dece", {dece - 0.5, dece + 0.5}}, {"laece", {2.5, 3.5}}}},
            {"bootstrap", {{"replicates", 200}, {"confidence", 0.95}, {"seed", 0}}}};
  if (method != "") {
    j["artefact"] = {{"task", "classification"}, {"method", method}, {"scope", "global"}, {"gamma", 0.2}};
    j["comparisons"] = json::array();
  }
  if (!spread.is_null()) j["refit_spread"] = spread;
  return j;
}

}  // namespace

TEST_CASE("tables show the refits' half-width beside the bootstrap's", "[report_refit]") {
  std::vector<Result> r = {ResultFromJson(Doc("uncalibrated", "", 10, nullptr), "u.json"),
                           ResultFromJson(Doc("cls-TS-global", "TS", 8, Spread({7.25, 7.75})), "ts.json")};
  SortResults(r);
  const Table t = InDistributionTable(r, "classification", {"dece", "laece"});
  REQUIRE(t.rows.size() == 2);
  CHECK(t.refit);
  CHECK(t.refit_replicates == 20);
  CHECK(t.refit_confidence == 0.9);
  CHECK(*t.rows[1].refit_half_widths[0] == 0.25);  // (7.75 - 7.25) / 2
  CHECK_FALSE(t.rows[1].refit_half_widths[1]);      // a refit left LaECE undefined
  CHECK_FALSE(t.rows[0].refit_half_widths[0]);      // the detector has no fit to redo
  const std::string md = Markdown(t);
  INFO(md);
  CHECK(md.find("| TS global | **8.000 ± 0.500 (refit ± 0.250)** | **3.000 ± 0.500** |") != std::string::npos);
  CHECK(md.find("| uncalibrated | 10.000 ± 0.500 |") != std::string::npos);
  CHECK(md.find("90 % interval over 20 refits of the calibrator") != std::string::npos);
  const std::string csv = Csv(t);
  INFO(csv);
  CHECK(csv.find("row,dece,laece,dece_half_width,laece_half_width,dece_refit_half_width,laece_refit_half_width,"
                 "marks\n") == 0);
  CHECK(csv.find("TS global,8,3,0.5,0.5,0.25,,") != std::string::npos);
}

TEST_CASE("a table without refits shows none", "[report_refit]") {
  const std::vector<Result> r = {ResultFromJson(Doc("cls-TS-global", "TS", 8, nullptr), "ts.json")};
  const Table t = InDistributionTable(r, "classification", {"dece"});
  CHECK_FALSE(t.refit);
  CHECK(Markdown(t).find("refit") == std::string::npos);
  CHECK(Csv(t).find("refit") == std::string::npos);
}

TEST_CASE("a malformed refit_spread is refused naming the file and member", "[report_refit]") {
  for (const json& bad : {json{{"replicates", 20}}, Spread({7.75, 7.25}), Spread("wide")}) {
    INFO(bad);
    try {
      ResultFromJson(Doc("cls-TS-global", "TS", 8, bad), "ts.json");
      FAIL("accepted");
    } catch (const calib::Error& e) {
      CHECK(e.code() == calib::ErrorCode::kInvalidData);
      CHECK(std::string(e.what()).find("ts.json: refit_spread") != std::string::npos);
    }
  }
}
