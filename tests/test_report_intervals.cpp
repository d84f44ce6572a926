// calib report on results of calib sweep --bootstrap: each figure with its
// half-width, and better/worse only where the paired interval excludes 0,
// on hand-made results whose intervals are worked out by hand.
#include <catch2/catch.hpp>

#include "calib/error.hpp"
#include "report/rank.hpp"
#include "report/tables.hpp"

using namespace calib::report;
using nlohmann::json;

namespace {

// A metrics document as calib sweep --bootstrap writes it (the members the
// report reads).
json Doc(const std::string& id, const std::string& method, double dece, json intervals, json comparisons) {
  json j = {{"schema", "calib.evaluation"}, {"label", id}, {"split", "val-test"}, {"thresholds", {0.1}},
            {"metrics", {{"dece", dece}, {"laece", 3.0}}}, {"intervals", std::move(intervals)},
            {"bootstrap", {{"replicates", 200}, {"confidence", 0.9}, {"seed", 0}}}};
  if (method != "") {
    j["artefact"] = {{"task", "classification"}, {"method", method}, {"scope", "global"}, {"gamma", 0.2}};
    j["comparisons"] = std::move(comparisons);
  }
  return j;
}

json Pair(const std::string& a, const std::string& b, const std::string& metric, double lo, double hi) {
  return {{"a", a}, {"b", b}, {"metric", metric}, {"difference", (lo + hi) / 2}, {"interval", {lo, hi}},
          {"share_a_better", 0.5}};
}

std::vector<Result> Results() {
  const json ts_iv = {{"dece", {7.5, 8.5}}, {"laece", {2.0, 4.0}}};
  std::vector<Result> r = {
      ResultFromJson(Doc("uncalibrated", "", 10, {{"dece", {9.0, 11.0}}, {"laece", nullptr}}, nullptr), "u.json"),
      ResultFromJson(Doc("cls-TS-global", "TS", 8, ts_iv, json::array()), "ts.json"),
      // DA-TS: D-ECE 6 against 8, paired interval [-3, -1]: better; LaECE
      // equal figures, interval [-0.5, 0.25]: no mark.
      ResultFromJson(Doc("cls-DA-TS-global-g0.2", "DA-TS", 6, {{"dece", {5.5, 6.75}}, {"laece", {2.5, 3.5}}},
                         {Pair("cls-DA-TS-global-g0.2", "uncalibrated", "dece", -5, -3),
                          Pair("cls-DA-TS-global-g0.2", "cls-TS-global", "dece", -3, -1),
                          Pair("cls-DA-TS-global-g0.2", "cls-TS-global", "laece", -0.5, 0.25)}),
                     "dats.json"),
      // DA-PS has no naive PS in the sweep: no mark.
  };
  SortResults(r);
  return r;
}

}  // namespace

TEST_CASE("tables show half-widths and mark only where the paired interval excludes 0", "[report_intervals]") {
  const Table t = InDistributionTable(Results(), "classification", {"dece", "laece"});
  REQUIRE(t.rows.size() == 3);
  CHECK(t.intervals);
  CHECK(t.confidence == 0.9);
  CHECK(t.rows[2].label == "DA-TS global g=0.2");
  CHECK(t.rows[2].marks[0] == Mark::kBetter);
  CHECK(t.rows[2].marks[1] == Mark::kNone);  // 3 against 3 and an interval holding 0
  CHECK(*t.rows[2].half_widths[0] == 0.625);  // (6.75 - 5.5) / 2
  CHECK(*t.rows[1].half_widths[1] == 1.0);
  CHECK_FALSE(t.rows[0].half_widths[1]);  // the detector's LaECE interval is null
  const std::string md = Markdown(t);
  INFO(md);
  CHECK(md.find("| DA-TS global g=0.2 | **6.000 ± 0.625** (better) | **3.000 ± 0.500** |") != std::string::npos);
  CHECK(md.find("| uncalibrated | 10.000 ± 1.000 | **3.000** |") != std::string::npos);
  CHECK(md.find("only where the 90 % interval of their paired difference excludes 0") != std::string::npos);
  const std::string csv = Csv(t);
  INFO(csv);
  CHECK(csv.find("row,dece,laece,dece_half_width,laece_half_width,marks\n") == 0);
  CHECK(csv.find("DA-TS global g=0.2,6,3,0.625,0.5,dece:better;dece:best;laece:best\n") != std::string::npos);
  CHECK(Latex(t).find("\\textbf{6.000 $\\pm$ 0.625}$\\downarrow$") != std::string::npos);
  CHECK(Html(t).find("6.000 ± 0.625<span class='better'") != std::string::npos);
}

TEST_CASE("a paired interval that lies above 0 marks worse; none without a comparison", "[report_intervals]") {
  std::vector<Result> r = Results();
  for (Result& x : r)
    if (x.id == "cls-DA-TS-global-g0.2") x.bootstrap.comparisons[{"cls-TS-global", "dece"}] = {0.1, 0.4};
  CHECK(InDistributionTable(r, "classification", {"dece"}).rows[2].marks[0] == Mark::kWorse);
  for (Result& x : r)
    if (x.id == "cls-DA-TS-global-g0.2") x.bootstrap.comparisons.clear();
  CHECK(InDistributionTable(r, "classification", {"dece"}).rows[2].marks[0] == Mark::kNone);
}

TEST_CASE("a malformed interval in a metrics file is refused naming the file and member", "[report_intervals]") {
  json j = Doc("uncalibrated", "", 10, {{"dece", {11.0, 9.0}}}, nullptr);
  try {
    ResultFromJson(j, "bad.json");
    FAIL("accepted");
  } catch (const calib::Error& e) {
    CHECK(std::string(e.what()).find("bad.json: intervals.dece is not an interval") != std::string::npos);
    CHECK(e.code() == calib::ErrorCode::kInvalidData);
  }
}
