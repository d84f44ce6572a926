// calib report's steps on hand-made results: ranking, the marks of the
// tables, the means of the shift table, and the compact metrics writer's
// pooled curves, each against figures worked out by hand.
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/io/evaluation_json.hpp"
#include "report/plots.hpp"
#include "report/rank.hpp"
#include "report/svg.hpp"
#include "report/tables.hpp"

using namespace calib::report;
using nlohmann::json;

namespace {

Result Make(const std::string& id, const std::string& split, const std::string& task, const std::string& method,
            const std::string& scope, double gamma, std::map<std::string, double> metrics) {
  Result r;
  r.id = id;
  r.split = split;
  r.calibrated = id != "uncalibrated";
  r.task = r.calibrated ? task : "";
  r.method = r.calibrated ? method : "";
  r.scope = r.calibrated ? scope : "";
  r.gamma = gamma;
  r.metrics = std::move(metrics);
  r.thresholds = {0.1, 0.3};
  return r;
}

std::vector<Result> Sample() {
  // Deliberately out of order: SortResults must rank them.
  std::vector<Result> r = {
      Make("cls-DA-PS-global-g0.2", "val-test", "classification", "DA-PS", "global", 0.2, {{"dece", 7}}),
      Make("cls-TS-global", "val-test", "classification", "TS", "global", 0.2, {{"dece", 8}, {"laece", 3}}),
      Make("cls-DA-TS-global-g0.2", "val-test", "classification", "DA-TS", "global", 0.2, {{"dece", 6}, {"laece", 4}}),
      Make("cls-PS-global", "val-test", "classification", "PS", "global", 0.2, {{"dece", 5}}),
      Make("uncalibrated", "val-test", "", "", "", 0, {{"dece", 10}, {"laece", 3}}),
      Make("cls-DA-TS-global-g0.1", "val-test", "classification", "DA-TS", "global", 0.1, {{"dece", 9}}),
      // Shifted splits: fog at severities 1 and 2, snow at 1.
      Make("uncalibrated", "fog-1", "", "", "", 0, {{"dece", 12}}),
      Make("uncalibrated", "fog-2", "", "", "", 0, {{"dece", 16}}),
      Make("uncalibrated", "snow-1", "", "", "", 0, {{"dece", 20}}),
      Make("cls-DA-TS-global-g0.2", "fog-1", "classification", "DA-TS", "global", 0.2, {{"dece", 2}}),
      Make("cls-DA-TS-global-g0.2", "snow-1", "classification", "DA-TS", "global", 0.2, {{"dece", 4}}),
  };
  SortResults(r);
  return r;
}

}  // namespace

TEST_CASE("report ranks uncalibrated first, then the library's method order and gammas ascending", "[report]") {
  const auto r = Sample();
  std::vector<std::string> ids;
  for (const auto& x : r)
    if (x.split == "val-test") ids.push_back(x.id);
  CHECK(ids == std::vector<std::string>{"uncalibrated", "cls-TS-global", "cls-PS-global", "cls-DA-TS-global-g0.1",
                                        "cls-DA-TS-global-g0.2", "cls-DA-PS-global-g0.2"});
  CHECK(NaiveOf("DA-IR") == "IR");
  CHECK(NaiveOf("HB").empty());
  CHECK(FamilyOf("DA-TS") == "TS");
  CHECK(FamilyColour("TS") == FamilyColour(FamilyOf("DA-TS")));
  CHECK(FamilyColour("TS") != FamilyColour("PS"));
  const auto fog = ParseShiftSplit("fog-2");
  REQUIRE(fog);
  CHECK(fog->corruption == "fog");
  CHECK(fog->severity == 2);
  const auto dashed = ParseShiftSplit("motion-blur-3");
  REQUIRE(dashed);
  CHECK(dashed->corruption == "motion-blur");
  CHECK_FALSE(ParseShiftSplit("val-test"));
  CHECK_FALSE(ParseShiftSplit("fog-"));
  CHECK(OrderedSplits(r) == std::vector<std::string>{"val-test", "fog-1", "fog-2", "snow-1"});
}

TEST_CASE("in-distribution table marks the lowest figure and density-aware rows against naive", "[report]") {
  const Table t = InDistributionTable(Sample(), "classification", {"dece", "laece"});
  REQUIRE(t.rows.size() == 6);
  CHECK(t.rows[0].label == "uncalibrated");
  CHECK(t.rows[3].label == "DA-TS global g=0.1");
  // DA-TS g=0.1 (9) is worse than TS global (8), g=0.2 (6) better; DA-PS (7) worse than PS (5).
  CHECK(t.rows[3].marks[0] == Mark::kWorse);
  CHECK(t.rows[4].marks[0] == Mark::kBetter);
  CHECK(t.rows[5].marks[0] == Mark::kWorse);
  CHECK(t.rows[4].marks[1] == Mark::kWorse);  // laece 4 against TS's 3
  CHECK(t.rows[1].marks[0] == Mark::kNone);   // naive rows carry no mark
  CHECK(t.rows[3].marks[1] == Mark::kNone);   // no laece for g=0.1
  // Lowest D-ECE: PS global (5), row 2; LaECE ties at 3: uncalibrated and TS.
  const auto best = BestRows(t);
  CHECK(best[0] == std::vector<size_t>{2});
  CHECK(best[1] == std::vector<size_t>{0, 1});
  const std::string html = Html(t);
  CHECK(html.find("<td class='best' title='best in the column'>5.000</td>") != std::string::npos);
  CHECK(Markdown(t).find("| PS global | **5.000** | - |") != std::string::npos);
  CHECK(Csv(t).find("PS global,5,,dece:best") != std::string::npos);
}

TEST_CASE("mAP and NDS count higher as better: best marks, marks against naive, the shift summary", "[report]") {
  std::vector<Result> r = {
      Make("uncalibrated", "val-test", "", "", "", 0, {{"dece", 10}, {"map", 40}, {"nds", 50}}),
      Make("cls-TS-global", "val-test", "classification", "TS", "global", 0.2, {{"dece", 8}, {"map", 40}, {"nds", 50}}),
      Make("cls-DA-TS-global-g0.2", "val-test", "classification", "DA-TS", "global", 0.2,
           {{"dece", 6}, {"map", 41}, {"nds", 49}}),
      // Shifted: TS's mAP 30 and 20 (mean 25), DA-TS 33 and 21 (mean 27); the
      // uncalibrated row on fog-1 only; no NDS for DA-TS on snow-1.
      Make("uncalibrated", "fog-1", "", "", "", 0, {{"dece", 12}, {"map", 30}, {"nds", 40}}),
      Make("cls-TS-global", "fog-1", "classification", "TS", "global", 0.2, {{"dece", 11}, {"map", 30}, {"nds", 40}}),
      Make("cls-TS-global", "snow-1", "classification", "TS", "global", 0.2, {{"dece", 13}, {"map", 20}, {"nds", 30}}),
      Make("cls-DA-TS-global-g0.2", "fog-1", "classification", "DA-TS", "global", 0.2,
           {{"dece", 9}, {"map", 33}, {"nds", 42}}),
      Make("cls-DA-TS-global-g0.2", "snow-1", "classification", "DA-TS", "global", 0.2, {{"dece", 7}, {"map", 21}}),
  };
  SortResults(r);
  const Table t = InDistributionTable(r, "classification", {"dece", "map", "nds"});
  REQUIRE(t.rows.size() == 3);
  CHECK(t.rows[2].label == "DA-TS global g=0.2");
  CHECK(t.rows[2].marks[0] == Mark::kBetter);  // D-ECE 6 below TS's 8
  CHECK(t.rows[2].marks[1] == Mark::kBetter);  // mAP 41 above TS's 40
  CHECK(t.rows[2].marks[2] == Mark::kWorse);   // NDS 49 below TS's 50
  const auto best = BestRows(t);
  CHECK(best[0] == std::vector<size_t>{2});     // the lowest D-ECE
  CHECK(best[1] == std::vector<size_t>{2});     // the highest mAP
  CHECK(best[2] == std::vector<size_t>{0, 1});  // NDS ties at 50
  // The arrow points the way the figure moved: up for DA-TS's higher mAP.
  const std::string html = Html(t);
  CHECK(html.find("<td class='best' title='best in the column'>41.000<span class='better' "
                  "title='better than its naive method'>&#9650;</span></td>") != std::string::npos);
  CHECK(html.find("49.000<span class='worse' title='worse than its naive method'>&#9660;</span>") !=
        std::string::npos);
  CHECK(Latex(t).find("41.000}$\\uparrow$") != std::string::npos);

  const Table shift = ShiftSummaryTable(r, "classification", {"dece", "map", "nds"});
  REQUIRE(shift.rows.size() == 3);
  CHECK(shift.rows[0].label == "uncalibrated");
  CHECK(shift.rows[0].values == std::vector<std::optional<double>>{12.0, 30.0, 40.0});
  CHECK(shift.rows[1].values == std::vector<std::optional<double>>{12.0, 25.0, 35.0});
  // NDS: the mean over the splits that have it (fog-1's 42 alone).
  CHECK(shift.rows[2].values == std::vector<std::optional<double>>{8.0, 27.0, 42.0});
}

TEST_CASE("shift table averages severities per corruption, then corruptions", "[report]") {
  const Table t = ShiftTable(Sample(), "classification", "dece");
  CHECK(t.columns == std::vector<std::string>{"fog", "snow", "mean"});
  REQUIRE(t.rows.size() == 2);
  CHECK(t.rows[0].label == "uncalibrated");
  CHECK(*t.rows[0].values[0] == 14);  // (12 + 16) / 2
  CHECK(*t.rows[0].values[1] == 20);
  CHECK(*t.rows[0].values[2] == 17);  // (14 + 20) / 2
  CHECK(t.rows[1].label == "DA-TS global g=0.2");
  CHECK(*t.rows[1].values[2] == 3);  // (2 + 4) / 2
}

TEST_CASE("gamma table and charts take every gamma swept", "[report]") {
  const auto r = Sample();
  const auto t = GammaTable(r, "classification", "dece");
  REQUIRE(t);
  CHECK(t->columns == std::vector<std::string>{"g=0.1 ID", "g=0.1 shift", "g=0.2 ID", "g=0.2 shift"});
  REQUIRE(t->rows.size() == 2);  // DA-TS global, DA-PS global
  CHECK(t->rows[0].label == "DA-TS global");
  CHECK(*t->rows[0].values[0] == 9);
  CHECK_FALSE(t->rows[0].values[1]);   // g=0.1 has no shifted results
  CHECK(*t->rows[0].values[3] == 3);   // (2 + 4) / 2
  CHECK_FALSE(GammaTable(r, "regression", "mca_xyz"));
  // The density-aware line of the summary is the gamma with the lowest in-distribution D-ECE.
  const Lineup l = ChooseLineup(r, "classification", "global", "dece");
  CHECK(l.density_aware_id.at("TS") == "cls-DA-TS-global-g0.2");
  CHECK(l.naive_id.at("PS") == "cls-PS-global");
  const std::string charts = GammaCharts(r, "classification", "dece");
  size_t n = 0;
  for (size_t at = charts.find("<svg class='chart'"); at != std::string::npos; at = charts.find("<svg class='chart'", at + 1)) ++n;
  CHECK(n == 2);  // global scope only: in distribution and shifted
}

TEST_CASE("chart axes take round steps", "[report]") {
  Axes a;
  FitY(a, 23.5);  // 5 steps of 5 (steps of 2 would need 12)
  CHECK(a.ystep == 5);
  CHECK(a.y1 == 25);
  FitY(a, 0.9);  // 5 steps of 0.2 (steps of 0.1 would need 9)
  CHECK(a.ystep == Approx(0.2));
  CHECK(a.y1 == Approx(1.0));
  FitY(a, 6.0);  // exactly 6 steps of 1
  CHECK(a.ystep == 1);
  CHECK(a.y1 == 6);
  FitY(a, 0);  // nothing to show: the unit interval
  CHECK(a.y1 == 1);
}

TEST_CASE("metrics files pool curves over classes and drop per-class curves unless asked", "[report][json]") {
  using namespace calib;
  Evaluation e;
  ThresholdResult t;
  t.threshold = 0.1;
  t.metrics[0] = 1.0 / 3.0;
  ClassResult a, b;
  a.n_detections = 2;
  a.n_true_positives = 1;
  a.reliability = ReliabilityBins{{2, 0}, {0.2, NAN}, {0.5, NAN}, {0.4, NAN}};
  b.n_detections = 4;
  b.n_true_positives = 3;
  b.reliability = ReliabilityBins{{1, 3}, {0.5, 0.9}, {1.0, 2.0 / 3.0}, {0.7, 0.5}};
  for (int k = 0; k < 7; ++k) {
    a.coverage.push_back({{0, 0.5, 1}, {0, k == 0 ? 0.5 : k == 1 ? 1.0 : 0.0, 1}});
    b.coverage.push_back({{0, 0.5, 1}, {0, 0.25, 1}});
  }
  t.classes = {a, b};
  e.per_threshold = {t};
  e.metrics = t.metrics;
  e.class_means = {t.metrics, t.metrics};
  io::EvaluationContext ctx;
  ctx.curves = io::CurveDetail::kPooled;
  const json pooled = json::parse(io::EvaluationToJson(e, {"car", "bus"}, ctx).dump());
  // Bin 0: 2 detections at 0.2 (precision 0.5) and 1 at 0.5 (precision 1):
  // mean confidence 0.3, precision 2/3 to 4 digits; bin 1 only class b's.
  const json& rel = pooled["pooled_curves"]["reliability"][0];
  CHECK(rel["count"] == json::array({3, 3}));
  CHECK(rel["mean_confidence"][0].get<double>() == 0.3);
  CHECK(rel["precision"][0].get<double>() == 0.6667);
  CHECK(rel["mean_confidence"][1].get<double>() == 0.9);
  // Centre coverage at level 0.5: class a's x, y, z mean (0.5 + 1 + 0) / 3 = 0.5
  // with 1 true positive, class b's 0.25 with 3: (0.5 + 0.75) / 4 = 0.3125.
  CHECK(pooled["pooled_curves"]["coverage_xyz"][0] == json::array({0.0, 0.3125, 1.0}));
  CHECK(pooled["pooled_curves"]["coverage_levels"] == json::array({0.0, 0.5, 1.0}));
  CHECK_FALSE(pooled["per_class"]["car"]["per_threshold"][0].contains("curves"));
  // Scalars keep every bit.
  CHECK(pooled["metrics"]["dece"].get<double>() == 1.0 / 3.0);
  ctx.curves = io::CurveDetail::kPerClass;
  const json full = io::EvaluationToJson(e, {"car", "bus"}, ctx);
  CHECK(full["per_class"]["car"]["per_threshold"][0]["curves"]["reliability"]["count"] == json::array({2, 0}));
  CHECK(full.contains("pooled_curves"));
}

TEST_CASE("report: only the methods gamma changes enter the gamma ablation", "[report]") {
  calib::report::Result r;
  r.calibrated = true;
  r.task = "classification";
  for (const auto& [method, density, gamma] :
       std::vector<std::tuple<std::string, bool, bool>>{
           {"DA-TS", true, true}, {"DA-PS", true, true}, {"DA-IR", true, false},
           {"TS", false, false}, {"Beta", false, false}}) {
    r.method = method;
    INFO(method);
    CHECK(r.DensityAware() == density);
    CHECK(r.UsesGamma() == gamma);
  }
  r.task = "regression";
  r.method = "DA-TS";
  CHECK(r.UsesGamma());
  r.method = "Depth";
  CHECK(!r.UsesGamma());
  r.calibrated = false;
  r.method = "";
  CHECK(!r.DensityAware());
}
