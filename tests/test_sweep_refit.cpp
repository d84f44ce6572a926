// calib sweep --refit-bootstrap (docs/sweep.md, "Refit spread"): every
// refit's test figures, and their mean, deviation and percentile interval,
// equal those of tests/golden/refit/, where each refit is `calib fit` on an
// explicit copy of the drawn calibration frames (written with h5py) and the
// spread is numpy's; the same bits at any --jobs; R < 0 refused; R and its
// seed are part of the fingerprint.
#include <catch2/catch.hpp>
#include <cmath>

#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const fs::path kGolden = fs::path(CALIB_GOLDEN_DIR) / ".." / "refit" / "refit_golden.json";

struct Data {
  fs::path root;
  std::string args;  // everything but --out and --jobs
};

// The golden's synthetic data and sweep (make_refit_golden.py's).
Data MakeData(const std::string& name, const json& golden) {
  Data d;
  d.root = calib::test::TempDir(name);
  std::string synth = "synth --out '" + (d.root / "data").string() + "'";
  for (const auto& a : golden["synth"]) synth += " " + a.get<std::string>();
  REQUIRE(RunCalib(synth).exit_status == 0);
  d.args = "sweep --data '" + (d.root / "data" / "val.h5").string() + "' --shift '" +
           (d.root / "data" / "shift" / "snow-3.h5").string() +
           "' --methods cls:TS,cls:DA-TS,reg:TS --scopes global,classwise --gamma 0.2 --thresholds " +
           golden["thresholds"].get<std::string>() + " --refit-bootstrap " + golden["replicates"].dump() +
           " --refit-seed " + golden["seed"].dump() + " --refit-confidence " + golden["confidence"].dump();
  return d;
}

void CheckSpread(const json& actual, const json& expected) {
  REQUIRE(actual.is_object());
  // The refits' own figures: the same bits as the explicit refits'.
  CHECK(actual["values"] == expected["values"]);
  for (const char* member : {"mean", "sd"}) {
    INFO(member << ": calib " << actual[member] << ", numpy " << expected[member]);
    CHECK(std::abs(actual[member].get<double>() - expected[member].get<double>()) <= 1e-12);
  }
  for (size_t k = 0; k < 2; ++k) {
    INFO("interval end " << k << ": calib " << actual["interval"] << ", numpy " << expected["interval"]);
    CHECK(std::abs(actual["interval"][k].get<double>() - expected["interval"][k].get<double>()) <= 1e-12);
  }
}

}  // namespace

TEST_CASE("sweep --refit-bootstrap: each refit equals calib fit on the drawn frames, the spread numpy's",
          "[sweep_refit][cli]") {
  const json golden = calib::test::LoadJson(kGolden);
  const Data d = MakeData("sweep_refit", golden);
  REQUIRE(calib::test::RunShell("sha256sum '" + (d.root / "data" / "val.h5").string() + "'")
              .output.substr(0, 64) == golden["val_sha256"].get<std::string>());
  const fs::path out = d.root / "out";
  const auto r = RunCalib(d.args + " --out '" + out.string() + "' --jobs 2");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  const json draws = calib::test::LoadJson(out / "refit-draws.json");
  CHECK(draws["draws"] == golden["draws"]);
  CHECK(draws["seed"] == golden["seed"]);
  for (const auto& [file, figures] : golden["cases"].items()) {
    INFO(file);
    const json metrics = calib::test::LoadJson(out / "metrics" / file);
    const json& spread = metrics["refit_spread"];
    CHECK(spread["replicates"] == golden["replicates"]);
    CHECK(spread["seed"] == golden["seed"]);
    CHECK(spread["confidence"] == golden["confidence"]);
    CHECK(spread["figures"].size() == figures.size());
    for (const auto& [name, expected] : figures.items()) {
      INFO(name);
      CheckSpread(spread["figures"][name], expected);
    }
  }
  // The uncalibrated detector has no fit to redo.
  CHECK_FALSE(calib::test::LoadJson(out / "metrics" / "uncalibrated__val-test.json").contains("refit_spread"));

  // The same bits with one thread.
  const fs::path one = d.root / "one";
  REQUIRE(RunCalib(d.args + " --out '" + one.string() + "' --jobs 1").exit_status == 0);
  const auto many_files = calib::test::SweepMetrics(out), one_files = calib::test::SweepMetrics(one);
  REQUIRE(many_files.size() == 14);
  for (const auto& [name, text] : many_files) {
    INFO(name);
    CHECK(json::parse(text).value("refit_spread", json()) == json::parse(one_files.at(name)).value("refit_spread", json()));
  }
}

TEST_CASE("sweep --refit-bootstrap: R < 0 refused, R and its seed in the fingerprint", "[sweep_refit][cli]") {
  const fs::path root = calib::test::TempDir("sweep_refit_flags");
  REQUIRE(RunCalib("synth --out '" + (root / "data").string() + "' --samples 120 --shift-samples 40 --seed 4")
              .exit_status == 0);
  const std::string base = "sweep --data '" + (root / "data" / "val.h5").string() +
                           "' --methods cls:TS --scopes global --thresholds 0.1,0.3 --out '" +
                           (root / "out").string() + "'";
  for (const char* bad : {"-1", "-5", "x", "1.5", "100001"}) {
    INFO(bad);
    const auto refused = RunCalib(base + " --refit-bootstrap " + bad);
    CHECK(refused.exit_status == 2);
    CHECK(refused.output.find("--refit-bootstrap") != std::string::npos);
  }
  CHECK(RunCalib(base + " --refit-seed 3").exit_status == 2);  // without --refit-bootstrap
  CHECK_FALSE(fs::exists(root / "out" / "metrics" / "cls-TS-global__val-test.json"));

  REQUIRE(RunCalib(base + " --refit-bootstrap 2").exit_status == 0);
  const fs::path file = root / "out" / "metrics" / "cls-TS-global__val-test.json";
  const json first = calib::test::LoadJson(file);
  CHECK(first["refit_spread"]["replicates"] == 2);
  CHECK(first["fingerprint"]["refit_bootstrap"]["replicates"] == 2);
  CHECK(calib::test::LoadJson(root / "out" / "sweep-run.json")["outputs"]["cls-TS-global__val-test.json"] ==
        first["fingerprint"]);
  // A new seed redoes the file with other refits; no refits drop the member
  // and the draws' record.
  const auto reseeded = RunCalib(base + " --refit-bootstrap 2 --refit-seed 9");
  REQUIRE(reseeded.exit_status == 0);
  const json second = calib::test::LoadJson(file);
  CHECK(second["refit_spread"]["seed"] == 9);
  CHECK(second["refit_spread"]["figures"]["dece"]["values"] != first["refit_spread"]["figures"]["dece"]["values"]);
  REQUIRE(RunCalib(base).exit_status == 0);
  CHECK_FALSE(calib::test::LoadJson(file).contains("refit_spread"));
  CHECK_FALSE(fs::exists(root / "out" / "refit-draws.json"));
}
