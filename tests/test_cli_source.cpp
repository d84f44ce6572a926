// Every command reads raw predictions (either form) through the one loader
// as it reads the detections file calib match writes of them: the same
// figures, fits and outputs; partners that do not fit the form are usage
// errors naming the flags.
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <functional>
#include <fstream>
#include <regex>

#include "calib/io/sha256.hpp"
#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

json EvaluateJson(const std::string& source, const std::string& extra = "") {
  const auto r = RunCalib("evaluate " + source + " --json - --no-curves" + extra);
  INFO(r.output.substr(0, 3000));
  REQUIRE(r.exit_status == 0);
  return json::parse(r.output);
}

struct RawData {
  fs::path dir, h5, results, gt, matched;
};

const RawData& Data() {
  static const RawData d = [] {
    RawData x;
    // One folder per process: ctest runs each case as its own process, in parallel.
    x.dir = calib::test::TempDir("cli_source-" + std::to_string(getpid()));
    REQUIRE(RunCalib("synth --out " + Q(x.dir) + " --samples 200 --no-shift --seed 6 --raw --raw-json").exit_status == 0);
    x.h5 = x.dir / "raw" / "val.h5";
    x.results = x.dir / "raw" / "val.results.json";
    x.gt = x.dir / "raw" / "val.gt.json";
    x.matched = x.dir / "matched.h5";
    REQUIRE(RunCalib("match --pred " + Q(x.h5) + " --out " + Q(x.matched)).exit_status == 0);
    return x;
  }();
  return d;
}

}  // namespace

TEST_CASE("evaluate on raw predictions equals evaluate on their matched file", "[source][cli]") {
  const RawData& d = Data();
  const json matched = EvaluateJson("--data " + Q(d.matched), " --part test");
  const json from_h5 = EvaluateJson("--data " + Q(d.h5), " --part test");
  const json from_json = EvaluateJson("--data " + Q(d.results) + " --gt " + Q(d.gt), " --part test");
  for (const json* raw : {&from_h5, &from_json}) {
    for (const char* member : {"metrics", "per_threshold", "per_class", "detection", "absent"}) {
      INFO(member);
      CHECK((*raw)[member] == matched[member]);
    }
    CHECK((*raw)["input"]["n_detections"] == matched["input"]["n_detections"]);
  }
  REQUIRE(matched.contains("detection"));
  CHECK(matched["detection"]["n_predictions"].get<int>() > 0);
  // The inputs are named with their digests; the matched file's own is its sha256.
  CHECK(matched["input"]["sha256"] == calib::io::Sha256OfFile(d.matched));
  CHECK(!matched["input"].contains("source"));
  const json& source = from_json["input"]["source"];
  CHECK(source["form"] == "nuscenes-json");
  CHECK(source["files"][0]["role"] == "predictions");
  CHECK(source["files"][0]["sha256"] == calib::io::Sha256OfFile(d.results));
  CHECK(source["files"][1]["role"] == "ground_truth");
  CHECK(source["files"][1]["path"] == d.gt.string());
  CHECK(source["match"]["match_distance"] == 2.0);
  CHECK(from_h5["input"]["source"]["form"] == "predictions-hdf5");
  CHECK(from_h5["input"]["sha256"] != calib::io::Sha256OfFile(d.h5));
  // The terminal says the input was matched on the fly.
  const auto t = RunCalib("evaluate --data " + Q(d.h5) + " --part test");
  CHECK(t.output.find("(matched on the fly)") != std::string::npos);
}

TEST_CASE("fit, apply and validate read raw predictions as their matched file", "[source][cli]") {
  const RawData& d = Data();
  const fs::path dir = calib::test::TempDir("cli_source_fit");
  const std::string fit = " --task cls --method DA-PS --scope classwise --thresholds 0.1,0.3 --fitter ceres";
  REQUIRE(RunCalib("fit --data " + Q(d.matched) + fit + " --out " + Q(dir / "a.json")).exit_status == 0);
  REQUIRE(RunCalib("fit --data " + Q(d.h5) + fit + " --out " + Q(dir / "b.json")).exit_status == 0);
  const json a = calib::test::LoadJson(dir / "a.json"), b = calib::test::LoadJson(dir / "b.json");
  REQUIRE(a["fits"].size() == b["fits"].size());
  // The same fits to the bit, but for their wall times.
  const std::function<void(json&)> timeless = [&](json& j) {
    if (j.is_object()) j.erase("seconds");
    if (j.is_structured())
      for (auto& member : j) timeless(member);
  };
  for (size_t k = 0; k < a["fits"].size(); ++k) {
    json x = a["fits"][k], y = b["fits"][k];
    timeless(x), timeless(y);
    CHECK(x == y);
  }
  CHECK(b["input"]["source"]["form"] == "predictions-hdf5");
  CHECK(b["input"]["n_detections"] == a["input"]["n_detections"]);
  // apply writes the matched file with the calibrated scores: the same figures.
  REQUIRE(RunCalib("apply --data " + Q(d.matched) + " --artefact " + Q(dir / "a.json") + " --threshold 0.3 --out " +
                   Q(dir / "a.h5")).exit_status == 0);
  const auto applied = RunCalib("apply --data " + Q(d.results) + " --gt " + Q(d.gt) + " --artefact " +
                                Q(dir / "a.json") + " --threshold 0.3 --out " + Q(dir / "b.h5"));
  INFO(applied.output);
  REQUIRE(applied.exit_status == 0);
  CHECK(RunCalib("validate " + Q(dir / "b.h5")).exit_status == 0);
  const json ea = EvaluateJson("--data " + Q(dir / "a.h5")), eb = EvaluateJson("--data " + Q(dir / "b.h5"));
  CHECK(ea["metrics"] == eb["metrics"]);
  CHECK(ea["detection"] == eb["detection"]);
  CHECK(eb["sources"]["confidence"] == "score_calibrated");
  // validate checks raw predictions and what they match into.
  const auto v = RunCalib("validate " + Q(d.h5));
  INFO(v.output);
  REQUIRE(v.exit_status == 0);
  CHECK(v.output.find("valid raw predictions (calib.predictions)") != std::string::npos);
  const auto vm = RunCalib("validate " + Q(d.matched));
  std::smatch count;
  REQUIRE(std::regex_search(vm.output, count, std::regex("\\n  ([0-9]+) detections, ")));
  CHECK(v.output.find("matched (DESIGN section 11's defaults): " + count[1].str() + " detections") != std::string::npos);
  CHECK(RunCalib("validate " + Q(d.results) + " --gt " + Q(d.gt)).exit_status == 0);
}

TEST_CASE("a source's partners must fit its form, and no command writes over a raw input", "[source][cli]") {
  const RawData& d = Data();
  const fs::path dir = calib::test::TempDir("cli_source_usage");
  struct Case {
    std::string args;
    int status;
    std::vector<std::string> fragments;
  };
  // A FIFO is refused without being opened (opening it would block), as
  // data alone, beside --gt, and as calib match's predictions.
  const fs::path fifo = dir / "fifo.json";
  fs::remove(fifo);
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  const std::vector<Case> cases = {
      {"evaluate --data " + Q(fifo), 3, {"fifo.json: is not a regular file"}},
      {"evaluate --data " + Q(fifo) + " --gt " + Q(d.gt), 3, {"fifo.json: is not a regular file"}},
      {"match --pred " + Q(fifo) + " --gt " + Q(d.gt) + " --out " + Q(dir / "m.h5"), 3, {"fifo.json"}},
      {"evaluate --data " + Q(d.matched) + " --gt " + Q(d.gt), 2, {"--gt does not apply here", "matched already"}},
      {"evaluate --data " + Q(d.results), 2, {"--gt: ", "is a nuScenes results JSON"}},
      {"evaluate --data " + Q(d.h5) + " --query " + Q(d.h5), 2, {"--query: only a results JSON"}},
      {"evaluate --data " + Q(d.results) + " --gt " + Q(d.h5), 2, {"is not JSON"}},
      {"fit --data " + Q(d.results) + " --gt " + Q(d.gt) + " --task cls --method TS --scope global --out " + Q(d.gt), 2,
       {"--out", "is the same file as --gt"}},
      {"apply --data " + Q(d.h5) + " --artefact " + Q(dir / "none.json") + " --threshold 0.3 --out " + Q(d.h5), 2,
       {"is the same file as --data"}},
      {"evaluate --data " + Q(dir / "absent.json") + " --gt " + Q(d.gt), 3, {"absent.json"}},
  };
  for (const Case& c : cases) {
    const auto r = RunCalib(c.args);
    INFO(c.args << "\n" << r.output);
    CHECK(r.exit_status == c.status);
    for (const auto& f : c.fragments) CHECK(r.output.find(f) != std::string::npos);
  }
  CHECK(!fs::exists(dir / "none.json"));
  CHECK(!fs::exists(dir / "m.h5"));
}
