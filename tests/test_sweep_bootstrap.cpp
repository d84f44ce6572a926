// calib sweep --bootstrap (docs/sweep.md, "Intervals"): every metrics file's
// intervals, comparisons and bootstrap record equal those calib evaluate
// gives for the same split, artefacts and resamples (evaluate's own figures
// are held to a numpy reference by test_bootstrap_golden.cpp); the same bits
// at any --jobs; the settings and the naive fit are part of the fingerprint.
#include <catch2/catch.hpp>
#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Data {
  fs::path root;
  std::string args;  // everything but --out and --jobs
};

Data MakeData(const std::string& name) {
  Data d;
  d.root = calib::test::TempDir(name);
  REQUIRE(RunCalib("synth --out '" + (d.root / "data").string() + "' --samples 240 --shift-samples 80 --seed 5")
              .exit_status == 0);
  d.args = "sweep --data '" + (d.root / "data" / "val.h5").string() + "' --shift '" +
           (d.root / "data" / "shift" / "snow-3.h5").string() +
           "' --methods cls:TS,cls:DA-TS,reg:TS,reg:DA-TS --scopes global --thresholds 0.1,0.3 --gamma 0.2 "
           "--bootstrap 40 --bootstrap-seed 3";
  return d;
}

using calib::test::ReadAll;

// calib evaluate's document of `split` with the artefacts of `ids` (in that
// order) on the sweep's resamples.
json Evaluate(const Data& d, const fs::path& out, const std::string& split, const std::vector<std::string>& ids) {
  std::string args = split == "val-test" ? "evaluate --data '" + (d.root / "data" / "val.h5").string() + "' --part test"
                                         : "evaluate --data '" + (d.root / "data" / "shift" / "snow-3.h5").string() + "'";
  args += " --thresholds 0.1,0.3 --bootstrap 40 --bootstrap-seed 3 --no-curves --json -";
  for (const std::string& id : ids) args += " --artefact '" + (out / "artefacts" / (id + ".json")).string() + "'";
  const auto r = RunCalib(args);
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  return json::parse(r.output);
}

// The comparisons whose a is results[a_index]'s label, without the labels.
std::vector<json> ComparisonsOf(const json& doc, const std::string& a_label) {
  std::vector<json> out;
  for (json c : doc["comparisons"]) {
    if (c["a"] != a_label) continue;
    c.erase("a");
    c.erase("b");
    out.push_back(c);
  }
  return out;
}

std::vector<json> Unlabelled(const json& comparisons) {
  std::vector<json> out;
  for (json c : comparisons) {
    c.erase("a");
    c.erase("b");
    out.push_back(c);
  }
  return out;
}

}  // namespace

TEST_CASE("sweep --bootstrap: intervals and comparisons equal calib evaluate's on the same resamples",
          "[sweep_bootstrap][cli]") {
  const Data d = MakeData("sweep_bootstrap");
  const fs::path out = d.root / "out";
  const auto r = RunCalib(d.args + " --out '" + out.string() + "' --jobs 2");
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  for (const std::string split : {"val-test", "snow-3"}) {
    INFO(split);
    // The detector: its intervals and the bootstrap record.
    const json detector = Evaluate(d, out, split, {});
    const json swept = calib::test::LoadJson(out / "metrics" / ("uncalibrated__" + split + ".json"));
    CHECK(swept["intervals"] == detector["intervals"]);
    CHECK(swept["bootstrap"] == detector["bootstrap"]);
    CHECK(swept["bootstrap"]["replicates"] == 40);
    CHECK_FALSE(swept.contains("comparisons"));
    for (const std::string task : {"cls", "reg"}) {
      INFO(task);
      const std::string naive = task + "-TS-global", aware = task + "-DA-TS-global-g0.2";
      // Evaluate with both artefacts: results[1] naive, results[2] aware;
      // the aware one's comparisons are against the detector, then TS.
      const json both = Evaluate(d, out, split, {naive, aware});
      REQUIRE(both["results"].size() == 3);
      const json naive_file = calib::test::LoadJson(out / "metrics" / (naive + "__" + split + ".json"));
      const json aware_file = calib::test::LoadJson(out / "metrics" / (aware + "__" + split + ".json"));
      CHECK(naive_file["intervals"] == both["results"][1]["intervals"]);
      CHECK(aware_file["intervals"] == both["results"][2]["intervals"]);
      CHECK(naive_file["metrics"] == both["results"][1]["metrics"]);
      const std::vector<json> naive_pairs = Unlabelled(naive_file["comparisons"]);
      const std::vector<json> aware_pairs = Unlabelled(aware_file["comparisons"]);
      CHECK(naive_pairs == ComparisonsOf(both, both["results"][1]["label"]));
      CHECK(aware_pairs == ComparisonsOf(both, both["results"][2]["label"]));
      // 5 classification or 4 regression figures against the detector, and
      // as many against the naive method.
      const size_t figures = task == "cls" ? 5 : 4;
      CHECK(naive_pairs.size() == figures);
      REQUIRE(aware_pairs.size() == 2 * figures);
      CHECK(aware_file["comparisons"][0]["b"] == "uncalibrated");
      CHECK(aware_file["comparisons"][figures]["b"] == naive);
      CHECK(aware_file["comparisons"][figures]["a"] == aware);
    }
  }
  // The same bits with one thread.
  const fs::path one = d.root / "one";
  REQUIRE(RunCalib(d.args + " --out '" + one.string() + "' --jobs 1").exit_status == 0);
  const auto many_files = calib::test::SweepMetrics(out), one_files = calib::test::SweepMetrics(one);
  REQUIRE(many_files.size() == 10);
  for (const auto& [name, text] : many_files) {
    INFO(name);
    const json a = json::parse(text), b = json::parse(one_files.at(name));
    CHECK(a["intervals"] == b["intervals"]);
    CHECK(a.value("comparisons", json()) == b.value("comparisons", json()));
    CHECK(a["metrics"] == b["metrics"]);
  }
}

TEST_CASE("sweep --bootstrap: the settings and the naive fit are part of the fingerprint",
          "[sweep_bootstrap][cli]") {
  const Data d = MakeData("sweep_bootstrap_fingerprint");
  const fs::path out = d.root / "out";
  const std::string run = d.args + " --out '" + out.string() + "' --jobs 2";
  REQUIRE(RunCalib(run).exit_status == 0);
  const json manifest = calib::test::LoadJson(out / "sweep-run.json");
  const json& aware = manifest["outputs"]["cls-DA-TS-global-g0.2__val-test.json"];
  CHECK(aware["bootstrap"]["replicates"] == 40);
  CHECK(aware["bootstrap"]["seed"] == 3);
  CHECK(aware["bootstrap"]["compared_with"]["id"] == "cls-TS-global");
  CHECK_FALSE(manifest["outputs"]["cls-TS-global__val-test.json"]["bootstrap"].contains("compared_with"));
  CHECK(calib::test::LoadJson(out / "metrics" / "cls-DA-TS-global-g0.2__val-test.json")["fingerprint"] == aware);
  // Again: everything kept.
  const auto again = RunCalib(run);
  REQUIRE(again.exit_status == 0);
  const std::string log = ReadAll(out / "sweep.log");
  CHECK(log.find("redone") == std::string::npos);
  // Another seed: every metrics file redone, no artefact refitted.
  std::string reseed = run;
  reseed.replace(reseed.find("--bootstrap-seed 3"), 18, "--bootstrap-seed 4");
  const auto reseeded = RunCalib(reseed);
  INFO(reseeded.output);
  REQUIRE(reseeded.exit_status == 0);
  CHECK(calib::test::LoadJson(out / "metrics" / "uncalibrated__val-test.json")["bootstrap"]["seed"] == 4);
  CHECK(ReadAll(out / "sweep.log").find("redone") != std::string::npos);
  // Without --bootstrap: no intervals, and the flags that need it refused.
  const fs::path plain = d.root / "plain";
  std::string without = d.args.substr(0, d.args.find(" --bootstrap 40"));
  REQUIRE(RunCalib(without + " --out '" + plain.string() + "'").exit_status == 0);
  const json plain_file = calib::test::LoadJson(plain / "metrics" / "cls-DA-TS-global-g0.2__val-test.json");
  CHECK_FALSE(plain_file.contains("intervals"));
  CHECK_FALSE(plain_file["fingerprint"].contains("bootstrap"));
  const auto refused = RunCalib(without + " --out '" + plain.string() + "' --confidence 0.9");
  CHECK(refused.exit_status == 2);
  CHECK(refused.output.find("--confidence does not apply here") != std::string::npos);
}
