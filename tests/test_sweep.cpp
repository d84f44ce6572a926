// calib sweep: results equal calib evaluate's, re-runs resume, shards cover
// the unsharded run, and an interrupted run finishes to the same results.
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>

#include "calib/io/sha256.hpp"
#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using calib::test::ReadAll;

std::map<std::string, std::string> Metrics(const fs::path& dir) { return calib::test::SweepMetrics(dir); }

struct SweepData {
  fs::path root;
  std::string args;  // everything but --out
};

SweepData Data(const std::string& name) {
  SweepData d;
  d.root = calib::test::TempDir(name);
  REQUIRE(RunCalib("synth --out '" + (d.root / "data").string() + "' --samples 300 --shift-samples 80 --seed 2").exit_status == 0);
  d.args = "sweep --data '" + (d.root / "data" / "val.h5").string() + "' --shift '" +
           (d.root / "data" / "shift" / "snow-3.h5").string() +
           "' --methods cls:TS,cls:PS,cls:DA-PS,cls:IR,reg:TS --thresholds 0.1,0.3 --gamma 0.1,0.2 --fitter ceres";
  return d;
}

}  // namespace

TEST_CASE("sweep results equal calib evaluate on the same artefact and split", "[sweep][cli]") {
  const SweepData d = Data("sweep_equal");
  const fs::path out = d.root / "out";
  const auto r = RunCalib(d.args + " --out '" + out.string() + "' --jobs 2");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  // 1 uncalibrated + TS x2 + PS x2 + DA-PS x2 scopes x2 gammas + IR x2 + reg TS x2 = 13 jobs.
  CHECK(r.output.find("ran 13 of 13 jobs") != std::string::npos);
  CHECK(Metrics(out).size() == 26);
  for (const char* id : {"cls-DA-PS-classwise-g0.1", "reg-TS-global"}) {
    const json sweep = calib::test::LoadJson(out / "metrics" / (std::string(id) + "__snow-3.json"));
    const auto e = RunCalib("evaluate --data '" + (d.root / "data" / "shift" / "snow-3.h5").string() +
                            "' --artefact '" + (out / "artefacts" / (std::string(id) + ".json")).string() +
                            "' --json - --no-curves");
    REQUIRE(e.exit_status == 0);
    CHECK(json::parse(e.output)["metrics"] == sweep["metrics"]);
    const json val = calib::test::LoadJson(out / "metrics" / (std::string(id) + "__val-test.json"));
    CHECK(val["input"]["part"] == "test");
  }
  // The report's tables carry the same figures (CSV at full precision).
  const auto report = RunCalib("report '" + out.string() + "'");
  INFO(report.output);
  REQUIRE(report.exit_status == 0);
  for (const char* table : {"classification", "regression", "shift-classification", "shift-regression",
                            "gamma-classification"}) {
    CHECK(fs::exists(out / "report" / (std::string(table) + ".csv")));
    CHECK(fs::exists(out / "report" / (std::string(table) + ".tex")));
  }
  const json val = calib::test::LoadJson(out / "metrics" / "cls-DA-PS-classwise-g0.1__val-test.json");
  std::ifstream csv(out / "report" / "classification.csv");
  std::string line;
  bool found = false;
  while (std::getline(csv, line)) {
    if (line.rfind("DA-PS classwise g=0.1,", 0) != 0) continue;
    found = true;
    std::istringstream cells(line.substr(line.find(',') + 1));
    std::string dece, laece;
    std::getline(cells, dece, ',');
    std::getline(cells, laece, ',');
    CHECK(std::stod(dece) == val["metrics"]["dece"].get<double>());
    CHECK(std::stod(laece) == val["metrics"]["laece"].get<double>());
    // Marked better or worse than class-wise PS.
    CHECK(line.find("dece:") != std::string::npos);
  }
  CHECK(found);
  CHECK(report.output.find("| uncalibrated |") != std::string::npos);
  // One offline HTML page: the headline tables, then charts. Counted by hand:
  // shift 1 corruption x 2 tasks; gamma DA-PS in and out of distribution x 2
  // scopes; reliability (TS, PS with DA-PS, IR) x 2 scopes x 2 splits;
  // coverage and Mahalanobis reg TS x 2 scopes x 2 splits; density 1 corruption.
  const std::string html = ReadAll(out / "report" / "index.html");
  CHECK(html.find("<table class='figures' id='table-classification'>") < html.find("<section id='shift'>"));
  for (const auto& [section, charts] : std::vector<std::pair<std::string, size_t>>{
           {"headline", 0}, {"shift", 2}, {"gamma", 4}, {"reliability", 12}, {"coverage", 4},
           {"mahalanobis", 4}, {"density", 1}}) {
    const size_t begin = html.find("<section id='" + section + "'>");
    REQUIRE(begin != std::string::npos);
    const size_t end = html.find("</section>", begin);
    size_t svgs = 0;
    for (size_t at = html.find("<svg class='chart'", begin); at < end; at = html.find("<svg class='chart'", at + 1)) ++svgs;
    INFO(section);
    CHECK(svgs == charts);
  }
  CHECK(html.find("chi-square(3)") != std::string::npos);
  CHECK(html.find("http") == html.find("http://www.w3.org/2000/svg"));  // nothing fetched from the web
  CHECK(RunCalib("report '" + (d.root / "absent").string() + "'").exit_status == 3);
}

TEST_CASE("sweep resumes, shards and interruptions give the same results", "[sweep][cli]") {
  const SweepData d = Data("sweep_resume");
  const fs::path whole = d.root / "whole";
  REQUIRE(RunCalib(d.args + " --out '" + whole.string() + "'").exit_status == 0);
  const auto reference = Metrics(whole);

  // Three shards into one folder equal the unsharded run, and so do the
  // report's tables made from them.
  const fs::path sharded = d.root / "sharded";
  for (int k = 1; k <= 3; ++k)
    REQUIRE(RunCalib(d.args + " --out '" + sharded.string() + "' --shard " + std::to_string(k) + "/3").exit_status == 0);
  CHECK(Metrics(sharded) == reference);
  REQUIRE(RunCalib("report '" + whole.string() + "'").exit_status == 0);
  REQUIRE(RunCalib("report '" + sharded.string() + "'").exit_status == 0);
  for (const char* table : {"classification.csv", "regression.csv", "shift-classification.csv", "gamma-classification.csv"})
    CHECK(ReadAll(whole / "report" / table) == ReadAll(sharded / "report" / table));

  // A re-run keeps valid results and redoes missing or damaged ones.
  fs::remove(whole / "metrics" / "cls-TS-global__snow-3.json");
  { std::ofstream(whole / "artefacts" / "cls-IR-classwise.json") << "{\"schema\": \"calib.arte"; }
  { std::ofstream(whole / "metrics" / "reg-TS-global__val-test.json") << "truncated"; }
  const auto again = RunCalib(d.args + " --out '" + whole.string() + "'");
  REQUIRE(again.exit_status == 0);
  CHECK(Metrics(whole) == reference);
  const std::string log = ReadAll(whole / "sweep.log");
  CHECK(log.find("kept cls-DA-PS-global-g0.1") != std::string::npos);

  // Killed part-way (SIGKILL, three times, at different points of the
  // remaining work; the whole run takes about 0.4 s here), then re-run.
  const fs::path killed = d.root / "killed";
  for (const char* after : {"0.05", "0.15", "0.1"}) {
    std::system(("timeout -s KILL " + std::string(after) + " '" + std::string(CALIB_BINARY) + "' " + d.args +
                 " --out '" + killed.string() + "' > /dev/null 2>&1").c_str());
  }
  REQUIRE(RunCalib(d.args + " --out '" + killed.string() + "'").exit_status == 0);
  CHECK(Metrics(killed) == reference);

  // Interrupted with SIGINT, then re-run.
  const fs::path interrupted = d.root / "interrupted";
  std::system(("timeout -s INT 0.2 '" + std::string(CALIB_BINARY) + "' " + d.args +
               " --out '" + interrupted.string() + "' > /dev/null 2>&1").c_str());
  REQUIRE(RunCalib(d.args + " --out '" + interrupted.string() + "'").exit_status == 0);
  CHECK(Metrics(interrupted) == reference);
}

TEST_CASE("sweep rejects bad flags", "[sweep][cli]") {
  CHECK(RunCalib("sweep --data x.h5 --out /tmp/x --shard 4/3").exit_status == 2);
  CHECK(RunCalib("sweep --data x.h5 --out /tmp/x --methods TS").exit_status == 2);
  CHECK(RunCalib("sweep --data x.h5 --out /tmp/x --scopes sideways").exit_status == 2);
}

namespace {

// The status of each job in the lines a run appended to sweep.log, e.g.
// {"cls-TS-global": "redone: thresholds changed"}.
struct RunLog {
  std::map<std::string, std::string> status;  // job -> kept, done, redone
  std::map<std::string, std::string> line;
};

RunLog RunAndLog(const std::string& args, const fs::path& out) {
  const std::string before = fs::exists(out / "sweep.log") ? ReadAll(out / "sweep.log") : "";
  const auto r = RunCalib(args + " --out '" + out.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  const std::string log = ReadAll(out / "sweep.log");
  REQUIRE(log.compare(0, before.size(), before) == 0);
  RunLog result;
  std::istringstream lines(log.substr(before.size()));
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string time, status, job;
    words >> time >> status >> job;
    result.status[job] = status;
    result.line[job] = line;
  }
  return result;
}

}  // namespace

TEST_CASE("a sweep re-run redoes exactly the outputs a changed setting or input affects", "[sweep][cli]") {
  const fs::path root = calib::test::TempDir("sweep_fingerprint");
  REQUIRE(RunCalib("synth --out '" + (root / "data").string() + "' --samples 120 --shift-samples 40 --seed 2").exit_status == 0);
  const std::string val = (root / "data" / "val.h5").string();
  const fs::path shift = root / "data" / "shift" / "fog-1.h5";
  const std::string base = "sweep --data '" + val + "' --shift '" + shift.string() +
                           "' --methods cls:TS,cls:IR,cls:DA-TS --scopes global";
  const std::string settings = " --thresholds 0.3 --gamma 0.2 --fitter ceres";
  const fs::path out = root / "out";
  const std::vector<std::string> jobs = {"uncalibrated", "cls-TS-global", "cls-IR-global", "cls-DA-TS-global-g0.2"};

  RunLog run = RunAndLog(base + settings, out);
  for (const auto& job : jobs) CHECK(run.status[job] == "done");
  run = RunAndLog(base + settings, out);
  for (const auto& job : jobs) CHECK(run.status[job] == "kept");

  // Thresholds: every output depends on the grid.
  run = RunAndLog(base + " --thresholds 0.1,0.3 --gamma 0.2 --fitter ceres", out);
  for (const auto& job : jobs) {
    CHECK(run.status[job] == "redone");
    CHECK(run.line[job].find("thresholds changed") != std::string::npos);
  }
  CHECK(calib::test::LoadJson(out / "metrics" / "cls-TS-global__fog-1.json")["per_threshold"].size() == 2);
  // Back, after the metrics are gone: the artefacts of the other grid are
  // refitted, not dereferenced (this crashed before fingerprints).
  for (const auto& e : fs::directory_iterator(out / "metrics")) fs::remove(e.path());
  run = RunAndLog(base + settings, out);
  CHECK(run.status["cls-TS-global"] == "redone");
  CHECK(run.line["cls-TS-global"].find("thresholds changed") != std::string::npos);
  CHECK(run.status["uncalibrated"] == "done");

  // Gamma: only the density-aware fit of the new gamma is made.
  run = RunAndLog(base + " --thresholds 0.3 --gamma 0.3 --fitter ceres", out);
  CHECK(run.status["cls-DA-TS-global-g0.3"] == "done");
  for (const char* job : {"uncalibrated", "cls-TS-global", "cls-IR-global"}) CHECK(run.status[job] == "kept");
  CHECK(run.status.count("cls-DA-TS-global-g0.2") == 0);

  // Fitter: the fitted methods, not the closed-form IR nor the uncalibrated.
  run = RunAndLog(base + " --thresholds 0.3 --gamma 0.2 --fitter de", out);
  for (const char* job : {"cls-TS-global", "cls-DA-TS-global-g0.2"}) {
    CHECK(run.status[job] == "redone");
    CHECK(run.line[job].find("fitter changed") != std::string::npos);
  }
  for (const char* job : {"uncalibrated", "cls-IR-global"}) CHECK(run.status[job] == "kept");

  // Seed (DE): the same.
  run = RunAndLog(base + " --thresholds 0.3 --gamma 0.2 --fitter de --seed 5", out);
  for (const char* job : {"cls-TS-global", "cls-DA-TS-global-g0.2"}) {
    CHECK(run.status[job] == "redone");
    CHECK(run.line[job].find("seed changed") != std::string::npos);
  }
  for (const char* job : {"uncalibrated", "cls-IR-global"}) CHECK(run.status[job] == "kept");
  const std::string de_seed5 = settings.substr(0, settings.find(" --fitter")) + " --fitter de --seed 5";

  // Data of a shifted file: its metrics only; the fits and the val-test
  // metrics are kept.
  const std::string ts_val_test = ReadAll(out / "metrics" / "cls-TS-global__val-test.json");
  REQUIRE(RunCalib("synth --out '" + (root / "other").string() + "' --samples 120 --shift-samples 40 --seed 3").exit_status == 0);
  fs::copy_file(root / "other" / "shift" / "fog-1.h5", shift, fs::copy_options::overwrite_existing);
  run = RunAndLog(base + de_seed5, out);
  for (const auto& job : jobs) {
    CHECK(run.status[job] == "redone");
    CHECK(run.line[job].find("fog-1: data changed (sha256)") != std::string::npos);
    CHECK(run.line[job].find("val-test") == std::string::npos);
  }
  CHECK(ReadAll(out / "metrics" / "cls-TS-global__val-test.json") == ts_val_test);
  CHECK(calib::test::LoadJson(out / "metrics" / "cls-TS-global__fog-1.json")["input"]["sha256"] ==
        calib::io::Sha256OfFile(shift.string()));
  // Data of the validation file: everything.
  fs::copy_file(root / "other" / "val.h5", val, fs::copy_options::overwrite_existing);
  run = RunAndLog(base + de_seed5, out);
  for (const auto& job : jobs) {
    CHECK(run.status[job] == "redone");
    CHECK(run.line[job].find("data changed (sha256)") != std::string::npos);
  }
  // A result of the new settings equals a fresh sweep's.
  const fs::path fresh = root / "fresh";
  RunAndLog(base + de_seed5, fresh);
  for (const char* file : {"cls-TS-global__fog-1.json", "cls-DA-TS-global-g0.2__val-test.json", "uncalibrated__fog-1.json"})
    CHECK(ReadAll(out / "metrics" / file) == ReadAll(fresh / "metrics" / file));
}

TEST_CASE("a gamma ablation fits a map gamma does not change once, at the default gamma",
          "[sweep][cli]") {
  const SweepData d = Data("sweep_gamma_free");
  const fs::path out = d.root / "out";
  const auto r = RunCalib("sweep --data '" + (d.root / "data" / "val.h5").string() +
                          "' --methods cls:DA-IR,cls:DA-TS --scopes global --thresholds 0.3 "
                          "--gamma 0.1,0.3 --out '" + out.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  // 1 uncalibrated + DA-IR once (its isotonic feature has no phi) + DA-TS at 0.1 and 0.3.
  CHECK(r.output.find("ran 4 of 4 jobs") != std::string::npos);
  CHECK(fs::exists(out / "artefacts" / "cls-DA-IR-global-g0.2.json"));
  CHECK(!fs::exists(out / "artefacts" / "cls-DA-IR-global-g0.1.json"));
  CHECK(fs::exists(out / "artefacts" / "cls-DA-TS-global-g0.1.json"));
  CHECK(fs::exists(out / "artefacts" / "cls-DA-TS-global-g0.3.json"));
}

// calib report shows the results of the folder's last sweep and none of an
// earlier run's (shared/repro/sweep/stale_report.sh): the earlier run's
// files are listed as left out, with why, and never enter a table.
TEST_CASE("report shows only the last sweep's results and lists what it left out", "[sweep][report][cli]") {
  const fs::path root = calib::test::TempDir("sweep_one_run");
  for (const char* seed : {"1", "2"})
    REQUIRE(RunCalib("synth --out '" + (root / ("d" + std::string(seed))).string() +
                     "' --samples 300 --shift-samples 50 --seed " + seed)
                .exit_status == 0);
  const fs::path out = root / "r";
  auto sweep = [&](const std::string& data, const std::string& extra) {
    const auto r = RunCalib("sweep --data '" + (root / data / "val.h5").string() + "' --shift '" +
                            (root / data / "shift" / "snow-1.h5").string() +
                            "' --methods cls:TS,reg:DA-TS --scopes global --fitter ceres --out '" + out.string() +
                            "' " + extra);
    INFO(r.output);
    REQUIRE(r.exit_status == 0);
  };
  sweep("d1", "--thresholds 0.3");
  sweep("d2", "--thresholds 0.2 --gamma 0.2");
  const auto r = RunCalib("report '" + out.string() + "'");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  const std::string tables = ReadAll(out / "report" / "tables.md");
  // The first run's DA-TS at gamma 0.3 is in metrics/ but not in any table.
  CHECK(fs::exists(out / "metrics" / "reg-DA-TS-global-g0.3__val-test.json"));
  CHECK(tables.find("g=0.3") == std::string::npos);
  CHECK(tables.find("g=0.2") != std::string::npos);
  CHECK(tables.find("## Left out") != std::string::npos);
  CHECK(tables.find("2 metrics files left out, not asked for by the last sweep") != std::string::npos);
  CHECK(tables.find("reg-DA-TS-global-g0.3__snow-1.json, reg-DA-TS-global-g0.3__val-test.json") !=
        std::string::npos);
  const std::string page = ReadAll(out / "report" / "index.html");
  CHECK(page.find("not asked for by the last sweep") != std::string::npos);

  // A result of the last run's name with another run's fingerprint is left out too.
  const fs::path file = out / "metrics" / "cls-TS-global__val-test.json";
  json j = calib::test::LoadJson(file);
  j["fingerprint"]["thresholds"] = json::array({0.5});
  std::ofstream(file) << j.dump();
  REQUIRE(RunCalib("report '" + out.string() + "'").exit_status == 0);
  const std::string again = ReadAll(out / "report" / "tables.md");
  CHECK(again.find("1 metrics file left out, from another run (thresholds changed") != std::string::npos);
  CHECK(again.find("1 of the last sweep's 6 results are not there yet") != std::string::npos);

  // Without the manifest the folder is refused, saying how to make one.
  fs::remove(out / "sweep-run.json");
  const auto none = RunCalib("report '" + out.string() + "'");
  CHECK(none.exit_status == 3);
  CHECK(none.output.find("has no sweep-run.json") != std::string::npos);
  CHECK(none.output.find("run calib sweep on this folder again with the same flags") != std::string::npos);
}
