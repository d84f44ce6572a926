// The command line end to end: synth -> validate -> evaluate, exit statuses
// and error messages.
#include <catch2/catch.hpp>
#include <fstream>

#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;

TEST_CASE("synth, validate and evaluate work end to end", "[cli]") {
  const auto dir = calib::test::TempDir("cli_e2e");
  const auto synth = RunCalib("synth --out '" + dir.string() + "' --samples 300 --shift-samples 60 --seed 9");
  INFO(synth.output);
  REQUIRE(synth.exit_status == 0);
  REQUIRE(std::filesystem::exists(dir / "val.h5"));
  for (const char* c : {"snow", "fog", "motionblur", "brightness", "darkness", "beamsreducing",
                        "pointsreducing", "spatialmisalignment"}) {
    for (int s = 1; s <= 3; ++s) {
      CHECK(std::filesystem::exists(dir / "shift" / (std::string(c) + "-" + std::to_string(s) + ".h5")));
    }
  }
  const auto validate = RunCalib("validate '" + (dir / "shift" / "fog-2.h5").string() + "'");
  CHECK(validate.exit_status == 0);
  CHECK(validate.output.find("valid detections file") != std::string::npos);
  CHECK(validate.output.find("corruption fog severity 2") != std::string::npos);

  const auto eval = RunCalib("evaluate --data '" + (dir / "val.h5").string() +
                             "' --part test --thresholds 0.05:0.60:0.05 --json -");
  REQUIRE(eval.exit_status == 0);
  const json j = json::parse(eval.output);  // stdout holds nothing but the JSON
  for (const char* m : {"dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"}) {
    INFO(m);
    CHECK(j["metrics"][m].is_number());
  }
  CHECK(j["per_threshold"].size() == 12);
  CHECK(j["per_class"].size() == 10);
  CHECK(j["per_class"]["car"]["per_threshold"].size() == 12);
  CHECK(j["input"]["part"] == "test");
  CHECK(j["input"]["sha256"].get<std::string>().size() == 64);
  // The same seed writes the same file.
  const auto again = calib::test::TempDir("cli_e2e_again");
  REQUIRE(RunCalib("synth --out '" + again.string() + "' --samples 300 --shift-samples 60 --seed 9 --no-shift").exit_status == 0);
  const auto e1 = RunCalib("evaluate --data '" + (dir / "val.h5").string() + "' --json - --no-curves");
  const auto e2 = RunCalib("evaluate --data '" + (again / "val.h5").string() + "' --json - --no-curves");
  CHECK(json::parse(e1.output)["metrics"] == json::parse(e2.output)["metrics"]);
  CHECK(json::parse(e1.output)["input"]["sha256"] == json::parse(e2.output)["input"]["sha256"]);
}

TEST_CASE("the terminal table shows every class and the class mean", "[cli]") {
  const auto dir = calib::test::TempDir("cli_table");
  REQUIRE(RunCalib("synth --out '" + dir.string() + "' --samples 100 --no-shift").exit_status == 0);
  const auto eval = RunCalib("evaluate --data '" + (dir / "val.h5").string() + "' --part test");
  REQUIRE(eval.exit_status == 0);
  for (const char* row : {"car", "traffic_cone", "class mean", "D-ECE%", "KSxyz%"})
    CHECK(eval.output.find(row) != std::string::npos);
}

TEST_CASE("usage errors exit 2 and name the flag", "[cli]") {
  auto r = RunCalib("evaluate");
  CHECK(r.exit_status == 2);
  CHECK(r.output.find("--data") != std::string::npos);
  r = RunCalib("evaluate --data x.h5 --thresholds 0.5:0.1:0.1");
  CHECK(r.exit_status == 2);
  CHECK(r.output.find("--thresholds") != std::string::npos);
  r = RunCalib("evaluate --data x.h5 --part middle");
  CHECK(r.exit_status == 2);
  CHECK(r.output.find("--part") != std::string::npos);
  r = RunCalib("evaluate --data x.h5 --mca-variant foo");
  CHECK(r.exit_status == 2);
  r = RunCalib("frobnicate");
  CHECK(r.exit_status == 2);
  CHECK(r.output.find("unknown command 'frobnicate'") != std::string::npos);
  r = RunCalib("synth --out /tmp/never --samples 0");
  CHECK(r.exit_status == 2);
}

TEST_CASE("invalid data exits 3 naming the file", "[cli]") {
  const auto dir = calib::test::TempDir("cli_invalid");
  const auto bogus = dir / "bogus.h5";
  { std::ofstream(bogus) << "garbage"; }
  auto r = RunCalib("validate '" + bogus.string() + "'");
  CHECK(r.exit_status == 3);
  CHECK(r.output.find(bogus.string()) != std::string::npos);
  r = RunCalib("evaluate --data '" + (dir / "absent.h5").string() + "'");
  CHECK(r.exit_status == 3);
  // Nothing is written when evaluation fails.
  r = RunCalib("evaluate --data '" + bogus.string() + "' --json '" + (dir / "out.json").string() + "'");
  CHECK(r.exit_status == 3);
  CHECK_FALSE(std::filesystem::exists(dir / "out.json"));
}

TEST_CASE("absent regression figures are reported, not invented", "[cli]") {
  const std::string golden = std::string(CALIB_GOLDEN_DIR) + "/noreg.h5";
  const auto r = RunCalib("evaluate --data '" + golden + "' --json - --no-curves");
  REQUIRE(r.exit_status == 0);
  const json j = json::parse(r.output);
  CHECK(j["metrics"]["mca_xyz"].is_null());
  CHECK(j["absent"]["metrics"]["mca_xyz"].get<std::string>().find("mean") != std::string::npos);
  CHECK(j["metrics"]["dece"].is_number());
}
