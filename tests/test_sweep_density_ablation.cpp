// calib sweep --density-estimators (issue 28 item 5, the paper's estimator
// ablation): the refusals (exit 2 naming the flag, nothing written); the gda
// column equals, to the bit, a plain sweep on splits scored by calib density
// fit + calib density score; a re-run keeps everything; another
// --flow-epochs redoes the flow model only; calib report's ablation table
// carries the sub-sweeps' figures and the severity-3 means worked out here.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib/io/sha256.hpp"
#include "support.hpp"

using namespace calib;
using Catch::Matchers::Contains;
using calib::test::LoadJson;
using calib::test::ReadAll;
using calib::test::RunCalib;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

const char* kShifts[] = {"fog-1", "fog-3", "snow-3"};
const std::string kSweepFlags = " --methods cls:TS,cls:DA-TS,cls:DA-IR --scopes global --thresholds 0.1,0.3 "
                                "--fitter ceres --jobs 2";

std::string ShiftArgs(const fs::path& folder) {
  std::string out;
  for (const char* s : kShifts) out += " --shift " + Q(folder / (std::string(s) + ".h5"));
  return out;
}

// The plain pipeline: calib density fit gda on `train` into plain/gda.h5,
// then calib density score of `val` into plain/val.h5 and of each shifted
// split <name> of `shift_folder` into plain/shift/<name>.h5.
void ScorePlainly(const std::string& train, const fs::path& val, const fs::path& shift_folder,
                  const std::vector<std::string>& shifts, const fs::path& plain) {
  fs::create_directories(plain / "shift");
  REQUIRE(RunCalib("density fit --features " + train + " --estimator gda --quiet --out " + Q(plain / "gda.h5"))
              .exit_status == 0);
  REQUIRE(RunCalib("density score --quiet --model " + Q(plain / "gda.h5") + " --data " + Q(val) + " --out " +
                   Q(plain / "val.h5")).exit_status == 0);
  for (const auto& s : shifts)
    REQUIRE(RunCalib("density score --quiet --model " + Q(plain / "gda.h5") + " --data " +
                     Q(shift_folder / (s + ".h5")) + " --out " + Q(plain / "shift" / (s + ".h5"))).exit_status == 0);
}

// The lines of sweep.log after the first `skip`.
std::vector<std::string> LogLines(const fs::path& log, size_t skip = 0) {
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return std::vector<std::string>(lines.begin() + static_cast<std::ptrdiff_t>(std::min(skip, lines.size())), lines.end());
}

// The CSV row labelled `label` of `csv`, split at commas.
std::vector<std::string> CsvRow(const std::string& csv, const std::string& label) {
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(label + ",", 0) != 0) continue;
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
    return cells;
  }
  return {};
}

size_t Column(const std::string& csv, const std::string& name) {
  const auto header = CsvRow(csv, "row");
  for (size_t k = 0; k < header.size(); ++k)
    if (header[k] == name) return k;
  FAIL("no column " << name);
  return 0;
}

}  // namespace

TEST_CASE("sweep --density-estimators: refusals name the flag and write nothing", "[ablation][sweep][cli]") {
  const fs::path dir = test::TempDir("ablation_refusals");
  REQUIRE(RunCalib("synth --out " + Q(dir) + " --samples 40 --shift-samples 30 --query-features").exit_status == 0);
  const std::string base = "sweep --data " + Q(dir / "val.h5") + " --out " + Q(dir / "res") + kSweepFlags;
  const std::string train = " --train-features " + Q(dir / "features" / "train.h5");
  const struct {
    std::string args, flag, says;
  } cases[] = {
      {" --density-estimators gda,knn" + train, "--density-estimators", "'knn' is not an estimator"},
      {" --density-estimators gda,gda" + train, "--density-estimators", "listed twice"},
      {" --density-estimators gda", "--train-features", "needs --train-features"},
      {" --density-estimators gda --train-features " + Q(dir / "none.h5"), "--train-features", "no such file"},
      {" --density-estimators gda --flow-epochs 2" + train, "--flow-epochs", "names no flow"},
      {" --density-estimators flow --flow-epochs 1.5" + train, "--flow-epochs", "1.5"},
      {" --density-estimators gda,flow --gmm-components 3" + train, "--gmm-components", "names no gmm"},
      {" --density-estimators gmm --gmm-components 0" + train, "--gmm-components", "0"},
      {" --density-estimators gda --ablation-methods cls:TS" + train, "--ablation-methods",
       "not a density-aware method of this sweep"},
      {" --density-estimators gda --ablation-methods cls:DA-TS --da-ir-search full" + train, "--da-ir-search",
       "the estimators' sweeps of cls:DA-TS"},
      {" --density-estimators gda --ablation-gamma 0.2,-1" + train, "--ablation-gamma: not a gamma: '-1'", "[0, 1)"},
      {train, "--train-features", "belongs to --density-estimators"},
  };
  for (const auto& c : cases) {
    INFO(c.args);
    const auto r = RunCalib(base + c.args);
    CHECK(r.exit_status == 2);
    CHECK_THAT(r.output, Contains(c.flag) && Contains(c.says));
    CHECK_FALSE(fs::exists(dir / "res"));
  }
  const auto no_density = RunCalib("sweep --data " + Q(dir / "val.h5") + " --out " + Q(dir / "res") +
                                   " --methods cls:TS --density-estimators gda" + train);
  CHECK(no_density.exit_status == 2);
  CHECK_THAT(no_density.output, Contains("--density-estimators does not apply here"));
  CHECK_FALSE(fs::exists(dir / "res"));
}

TEST_CASE("sweep --density-estimators: gda's cells equal a plain sweep on gda-scored splits, to the bit",
          "[ablation][sweep][cli]") {
  const fs::path dir = test::TempDir("ablation_gda");
  REQUIRE(RunCalib("synth --out " + Q(dir) + " --samples 300 --shift-samples 100 --query-features").exit_status == 0);
  const std::string train = Q(dir / "features" / "train.h5");
  const std::string ablation = "sweep --data " + Q(dir / "val.h5") + ShiftArgs(dir / "shift") + " --out " +
                               Q(dir / "res") + kSweepFlags + " --density-estimators gda,flow --flow-epochs 2 " +
                               "--train-features " + train;
  const auto run = RunCalib(ablation);
  INFO(run.output);
  REQUIRE(run.exit_status == 0);

  // The plain pipeline: calib density fit and score, then a sweep of the
  // density-aware methods on the scored files.
  const fs::path plain = dir / "plain";
  ScorePlainly(train, dir / "val.h5", dir / "shift", {std::begin(kShifts), std::end(kShifts)}, plain);
  REQUIRE(RunCalib("sweep --data " + Q(plain / "val.h5") + ShiftArgs(plain / "shift") + " --out " +
                   Q(plain / "res") + " --methods cls:DA-TS,cls:DA-IR --scopes global --thresholds 0.1,0.3 "
                   "--fitter ceres --jobs 2").exit_status == 0);

  const fs::path gda = dir / "res" / "estimators" / "gda";
  CHECK(io::Sha256OfFile(gda / "model.h5") == io::Sha256OfFile(plain / "gda.h5"));
  int compared = 0;
  for (const std::string id : {"cls-DA-TS-global-g0.2", "cls-DA-IR-global-g0.2"}) {
    for (const std::string split : {"val-test", "fog-1", "fog-3", "snow-3"}) {
      const std::string name = id + "__" + split + ".json";
      const json a = LoadJson(gda / "metrics" / name), b = LoadJson(plain / "res" / "metrics" / name);
      INFO(name);
      for (const char* member : {"metrics", "per_threshold", "per_class"}) CHECK(a.at(member) == b.at(member));
      ++compared;
    }
  }
  CHECK(compared == 8);
  // The flow's density differs from gda's (else the ablation compares nothing).
  CHECK(LoadJson(dir / "res" / "estimators" / "flow" / "metrics" / "cls-DA-TS-global-g0.2__val-test.json").at("metrics") !=
        LoadJson(gda / "metrics" / "cls-DA-TS-global-g0.2__val-test.json").at("metrics"));

  // A re-run keeps every model, scored split and result.
  const size_t before = LogLines(dir / "res" / "sweep.log").size();
  const size_t gda_before = LogLines(gda / "sweep.log").size();
  REQUIRE(RunCalib(ablation).exit_status == 0);
  const auto again = LogLines(dir / "res" / "sweep.log", before);
  CHECK(again.size() > 10);
  for (const auto& line : again) CHECK_THAT(line, Contains(" kept "));
  for (const auto& line : LogLines(gda / "sweep.log", gda_before)) CHECK_THAT(line, Contains(" kept "));
  // Another flow setting redoes the flow's model (and what follows), not gda's.
  const size_t third = LogLines(dir / "res" / "sweep.log").size();
  std::string epochs3 = ablation;
  epochs3.replace(epochs3.find("--flow-epochs 2"), 15, "--flow-epochs 3");
  REQUIRE(RunCalib(epochs3).exit_status == 0);
  bool flow_redone = false;
  for (const auto& line : LogLines(dir / "res" / "sweep.log", third)) {
    if (line.find("density:gda") != std::string::npos) CHECK_THAT(line, Contains(" kept "));
    if (line.find(" redone density:flow ") != std::string::npos) {
      flow_redone = true;
      CHECK_THAT(line, Contains("settings changed"));
    }
  }
  CHECK(flow_redone);

  // The report's ablation table: gda's val-test cell is the plain sweep's
  // figure; the severity-3 cell the mean of fog-3 and snow-3 worked out here.
  const auto report = RunCalib("report " + Q(dir / "res"));
  REQUIRE(report.exit_status == 0);
  CHECK_THAT(report.output, Contains("Density estimator ablation"));
  const std::string csv = ReadAll(dir / "res" / "report" / "density-estimators-classification.csv");
  const auto row = CsvRow(csv, "cls DA-TS global g=0.2");
  REQUIRE(!row.empty());
  const double val_test =
      LoadJson(plain / "res" / "metrics" / "cls-DA-TS-global-g0.2__val-test.json").at("metrics").at("dece").get<double>();
  const double severity3 =
      (LoadJson(plain / "res" / "metrics" / "cls-DA-TS-global-g0.2__fog-3.json").at("metrics").at("dece").get<double>() +
       LoadJson(plain / "res" / "metrics" / "cls-DA-TS-global-g0.2__snow-3.json").at("metrics").at("dece").get<double>()) /
      2;
  CHECK(std::stod(row.at(Column(csv, "gda dece val-test"))) == val_test);
  CHECK(std::stod(row.at(Column(csv, "gda dece sev-3"))) == Approx(severity3).epsilon(1e-15));
  CHECK_FALSE(CsvRow(csv, "cls TS global").empty());  // the naive reference row
  CHECK(std::stod(CsvRow(csv, "cls TS global").at(Column(csv, "flow dece val-test"))) ==
        LoadJson(dir / "res" / "metrics" / "cls-TS-global__val-test.json").at("metrics").at("dece").get<double>());
}

TEST_CASE("sweep --density-estimators on raw predictions: the queries of the predictions file", "[ablation][sweep][cli]") {
  const fs::path dir = test::TempDir("ablation_raw");
  REQUIRE(RunCalib("synth --out " + Q(dir) + " --samples 200 --shift-samples 80 --raw --query-features").exit_status == 0);
  const std::string train = Q(dir / "features" / "train.h5");
  const auto run = RunCalib("sweep --data " + Q(dir / "raw" / "val.h5") + " --shift " +
                            Q(dir / "raw" / "shift" / "fog-3.h5") + " --out " + Q(dir / "res") +
                            " --methods cls:DA-PS --scopes global --thresholds 0.1 --density-estimators gda "
                            "--train-features " + train);
  INFO(run.output);
  REQUIRE(run.exit_status == 0);
  // calib density score matches a raw split and scores it; a plain sweep on
  // those files gives the ablation's figures.
  const fs::path plain = dir / "plain";
  ScorePlainly(train, dir / "raw" / "val.h5", dir / "raw" / "shift", {"fog-3"}, plain);
  REQUIRE(RunCalib("sweep --data " + Q(plain / "val.h5") + " --shift " + Q(plain / "shift" / "fog-3.h5") + " --out " +
                   Q(plain / "res") + " --methods cls:DA-PS --scopes global --thresholds 0.1").exit_status == 0);
  for (const std::string split : {"val-test", "fog-3"}) {
    const std::string name = "cls-DA-PS-global-g0.2__" + split + ".json";
    INFO(name);
    CHECK(LoadJson(dir / "res" / "estimators" / "gda" / "metrics" / name).at("metrics") ==
          LoadJson(plain / "res" / "metrics" / name).at("metrics"));
  }
}
