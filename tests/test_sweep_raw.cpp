// calib sweep on raw predictions: each split matched once into
// DIR/matched/, the results equal to the bit to those of the sweep on the
// files calib match writes, the matched files reused on a re-run and
// matched again (with the reason in sweep.log) when an input changes; the
// metrics files carry detection quality and the report's tables show mAP
// and NDS equal to calib evaluate's on the same artefact and split.
#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>

#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::map<std::string, json> Metrics(const fs::path& dir) {
  std::map<std::string, json> out;
  for (const auto& e : fs::directory_iterator(dir / "metrics"))
    if (e.path().extension() == ".json") out[e.path().filename().string()] = calib::test::LoadJson(e.path());
  return out;
}

// The lines a run added to sweep.log, by id (a job's id, or match:<split>).
std::map<std::string, std::string> RunAndLog(const std::string& args, const fs::path& out) {
  const std::string before = fs::exists(out / "sweep.log") ? ReadAll(out / "sweep.log") : "";
  const auto r = RunCalib(args + " --out " + Q(out));
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  std::istringstream lines(ReadAll(out / "sweep.log").substr(before.size()));
  std::map<std::string, std::string> by_id;
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string time, status, id;
    words >> time >> status >> id;
    by_id[id] = line.substr(time.size() + 1);
  }
  return by_id;
}

// A CSV row's cells by column name.
std::map<std::string, std::string> CsvRow(const fs::path& csv, const std::string& label) {
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  std::vector<std::string> names;
  std::istringstream h(header);
  for (std::string cell; std::getline(h, cell, ',');) names.push_back(cell);
  while (std::getline(in, line)) {
    if (line.rfind(label + ",", 0) != 0) continue;
    std::map<std::string, std::string> row;
    std::istringstream cells(line);
    size_t k = 0;
    for (std::string cell; std::getline(cells, cell, ',') && k < names.size(); ++k) row[names[k]] = cell;
    return row;
  }
  FAIL("no row " << label << " in " << csv);
  return {};
}

}  // namespace

TEST_CASE("a sweep on raw predictions equals the sweep on their matched files, and caches the match",
          "[sweep][source][cli]") {
  const fs::path root = calib::test::TempDir("sweep_raw");
  REQUIRE(RunCalib("synth --out " + Q(root / "data") + " --samples 300 --shift-samples 80 --seed 2 --raw").exit_status == 0);
  const fs::path raw_val = root / "data" / "raw" / "val.h5", raw_snow = root / "data" / "raw" / "shift" / "snow-3.h5";
  fs::create_directories(root / "m");
  const fs::path m_val = root / "m" / "val.h5", m_snow = root / "m" / "snow-3.h5";
  for (const auto& [in, out] : {std::pair{raw_val, m_val}, std::pair{raw_snow, m_snow}})
    REQUIRE(RunCalib("match --pred " + Q(in) + " --out " + Q(out)).exit_status == 0);
  const std::string settings = " --methods cls:TS,cls:DA-PS,reg:TS --thresholds 0.1,0.3 --gamma 0.1 --fitter ceres";
  const std::string on_raw = "sweep --data " + Q(raw_val) + " --shift " + Q(raw_snow) + settings;
  const fs::path a = root / "raw_out", b = root / "matched_out";
  auto log = RunAndLog(on_raw, a);
  CHECK(log["match:val-test"].find("done match:val-test") == 0);
  CHECK(log["match:snow-3"].find("no match cached") != std::string::npos);
  CHECK(fs::exists(a / "matched" / "val.h5"));
  CHECK(fs::exists(a / "matched" / "shift" / "snow-3.h5"));
  RunAndLog("sweep --data " + Q(m_val) + " --shift " + Q(m_snow) + settings, b);
  CHECK(!fs::exists(b / "matched"));

  // The same figures to the bit, detection quality included; only the
  // inputs' names differ.
  const auto from_raw = Metrics(a), from_matched = Metrics(b);
  REQUIRE(from_raw.size() == 14);  // (uncalibrated, TS x2, DA-PS x2, reg TS x2) x 2 splits
  REQUIRE(from_matched.size() == from_raw.size());
  for (const auto& [name, j] : from_raw) {
    INFO(name);
    REQUIRE(from_matched.count(name));
    const json& k = from_matched.at(name);
    for (const char* member : {"metrics", "per_threshold", "per_class", "pooled_curves", "absent"})
      CHECK(j[member] == k[member]);
    REQUIRE(j.contains("detection"));
    // Detection quality to the bit; its `score` names the artefact, each in
    // its own sweep folder.
    json jd = j["detection"], kd = k["detection"];
    const std::string js = jd["score"], ks = kd["score"];
    jd.erase("score"), kd.erase("score");
    CHECK(jd == kd);
    if (js != "score") {
      CHECK(js.find("artefact " + (a / "artefacts").string()) == 0);
      CHECK(ks.find("artefact " + (b / "artefacts").string()) == 0);
      CHECK(js.substr(js.find(" at threshold")) == ks.substr(ks.find(" at threshold")));
    } else {
      CHECK(ks == "score");
    }
    CHECK(j["input"]["source"]["form"] == "predictions-hdf5");
    CHECK(!k["input"].contains("source"));
  }
  // A regression artefact leaves the detector's scores: its detection quality is the detector's.
  CHECK(from_raw.at("reg-TS-global__snow-3.json")["detection"] == from_raw.at("uncalibrated__snow-3.json")["detection"]);
  CHECK(from_raw.at("cls-DA-PS-classwise-g0.1__snow-3.json")["detection"]["score"].get<std::string>().find("artefact ") == 0);

  // The tables show mAP and NDS (percent), equal to calib evaluate's on the
  // same artefact and split.
  REQUIRE(RunCalib("report " + Q(a)).exit_status == 0);
  const std::string artefact = (a / "artefacts" / "cls-DA-PS-classwise-g0.1.json").string();
  const auto e = RunCalib("evaluate --data " + Q(raw_val) + " --part test --artefact " + Q(artefact) + " --json - --no-curves");
  REQUIRE(e.exit_status == 0);
  const json evaluated = json::parse(e.output);
  const auto row = CsvRow(a / "report" / "classification.csv", "DA-PS classwise g=0.1");
  CHECK(std::stod(row.at("map")) == 100 * evaluated["detection"]["mean_ap"].get<double>());
  CHECK(std::stod(row.at("nds")) == 100 * evaluated["detection"]["nd_score"].get<double>());
  CHECK(std::stod(row.at("dece")) == evaluated["metrics"]["dece"].get<double>());
  const auto e_shift = RunCalib("evaluate --data " + Q(raw_snow) + " --artefact " + Q(artefact) + " --json - --no-curves");
  REQUIRE(e_shift.exit_status == 0);
  const json shifted = json::parse(e_shift.output);
  const auto shift_row = CsvRow(a / "report" / "shift-summary-classification.csv", "DA-PS classwise g=0.1");
  CHECK(std::stod(shift_row.at("map")) == 100 * shifted["detection"]["mean_ap"].get<double>());
  CHECK(std::stod(shift_row.at("nds")) == 100 * shifted["detection"]["nd_score"].get<double>());
  const std::string md = ReadAll(a / "report" / "tables.md");
  CHECK(md.find("| | dece | laece | laace | map | nds |") != std::string::npos);
  CHECK(md.find("| | dece | laece | map | nds |") != std::string::npos);
  const std::string html = ReadAll(a / "report" / "index.html");
  CHECK(html.find("<th>mAP %</th>") != std::string::npos);
  CHECK(html.find("id='table-shift-summary-classification'") != std::string::npos);

  // A re-run reads the matched files back and keeps every result.
  log = RunAndLog(on_raw, a);
  CHECK(log["match:val-test"].find("kept match:val-test") == 0);
  CHECK(log["match:snow-3"].find("kept match:snow-3") == 0);
  CHECK(log["cls-DA-PS-classwise-g0.1"].find("kept") == 0);
  CHECK(Metrics(a) == from_raw);

  // A changed input: that split matched again, its results redone, the others kept.
  const fs::path other = root / "other";
  REQUIRE(RunCalib("synth --out " + Q(other) + " --samples 300 --shift-samples 80 --seed 3 --raw").exit_status == 0);
  fs::copy_file(other / "raw" / "shift" / "snow-3.h5", raw_snow, fs::copy_options::overwrite_existing);
  log = RunAndLog(on_raw, a);
  CHECK(log["match:val-test"].find("kept") == 0);
  CHECK(log["match:snow-3"].find("redone match:snow-3") == 0);
  CHECK(log["match:snow-3"].find("predictions changed (sha256)") != std::string::npos);
  CHECK(log["uncalibrated"].find("snow-3: data changed (sha256)") != std::string::npos);
  const auto after = Metrics(a);
  CHECK(after.at("uncalibrated__val-test.json") == from_raw.at("uncalibrated__val-test.json"));
  CHECK(after.at("uncalibrated__snow-3.json")["metrics"] != from_raw.at("uncalibrated__snow-3.json")["metrics"]);

  // A matched file changed behind the sweep's back is never served.
  {
    std::fstream f(a / "matched" / "val.h5", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-1, std::ios::end);
    f.put('\x5a');
  }
  log = RunAndLog(on_raw, a);
  CHECK(log["match:val-test"].find("changed since it was matched") != std::string::npos);
  CHECK(log["uncalibrated"].find("kept") == 0);  // matched again into the same detections
  CHECK(Metrics(a).at("uncalibrated__val-test.json") == from_raw.at("uncalibrated__val-test.json"));
}

TEST_CASE("a sweep pairs raw shifts with their ground truth, and refuses what does not pair", "[sweep][source][cli]") {
  const fs::path root = calib::test::TempDir("sweep_raw_pairs");
  REQUIRE(RunCalib("synth --out " + Q(root) + " --samples 120 --shift-samples 40 --seed 2 --raw --raw-json").exit_status == 0);
  const fs::path raw = root / "raw";
  const std::string settings = " --methods cls:TS --scopes global --thresholds 0.3";
  // JSON shifts, each with its own ground truth (given once per --shift).
  const std::string json_sweep = "sweep --data " + Q(raw / "val.results.json") + " --gt " + Q(raw / "val.gt.json") +
                                 " --shift " + Q(raw / "shift" / "fog-1.results.json") + " --shift " +
                                 Q(raw / "shift" / "snow-2.results.json") + " --shift-gt " +
                                 Q(raw / "shift" / "fog-1.gt.json") + " --shift-gt " + Q(raw / "shift" / "snow-2.gt.json") +
                                 settings;
  const fs::path out = root / "json_out", h5_out = root / "h5_out";
  RunAndLog(json_sweep, out);
  CHECK(fs::exists(out / "metrics" / "cls-TS-global__fog-1.json"));  // fog-1.results.json's split is fog-1
  CHECK(fs::exists(out / "matched" / "shift" / "snow-2.h5"));
  // The HDF5 forms of the same boxes give the same figures.
  RunAndLog("sweep --data " + Q(raw / "val.h5") + " --shift " + Q(raw / "shift" / "fog-1.h5") + " --shift " +
                Q(raw / "shift" / "snow-2.h5") + settings,
            h5_out);
  for (const char* name : {"cls-TS-global__fog-1.json", "uncalibrated__snow-2.json", "cls-TS-global__val-test.json"}) {
    INFO(name);
    const json x = calib::test::LoadJson(out / "metrics" / name), y = calib::test::LoadJson(h5_out / "metrics" / name);
    CHECK(x["metrics"] == y["metrics"]);
    json xd = x["detection"], yd = y["detection"];  // `score` names each sweep's own artefact
    xd.erase("score"), yd.erase("score");
    CHECK(xd == yd);
  }
  struct Case {
    std::string args;
    std::vector<std::string> fragments;
  };
  const std::string two_shifts = " --shift " + Q(raw / "shift" / "fog-1.results.json") + " --shift " +
                                 Q(raw / "shift" / "snow-2.results.json");
  const std::vector<Case> cases = {
      {"sweep --data " + Q(raw / "val.h5") + two_shifts + " --shift-gt " + Q(raw / "val.gt.json") + " --shift-gt " +
           Q(raw / "val.gt.json") + " --shift-gt " + Q(raw / "val.gt.json"),
       {"--shift-gt: given 3 times for 2 --shift files"}},
      {"sweep --data " + Q(raw / "val.results.json") + two_shifts, {"--gt: ", "is a nuScenes results JSON"}},
      {"sweep --data " + Q(raw / "val.h5") + " --shift " + Q(raw / "shift" / "fog-1.h5") + " --shift " +
           Q(raw / "shift" / "fog-1.results.json") + " --shift-gt " + Q(raw / "shift" / "fog-1.gt.json"),
       {"split name 'fog-1' is also that of"}},
  };
  for (const Case& c : cases) {
    const auto r = RunCalib(c.args + settings + " --out " + Q(root / "refused"));
    INFO(c.args << "\n" << r.output);
    CHECK(r.exit_status == 2);
    for (const auto& f : c.fragments) CHECK(r.output.find(f) != std::string::npos);
  }
  // An input where the sweep keeps a matched split is refused.
  fs::create_directories(root / "over" / "matched");
  fs::copy_file(raw / "val.h5", root / "over" / "matched" / "val.h5");
  const auto r = RunCalib("sweep --data " + Q(root / "over" / "matched" / "val.h5") + settings + " --out " + Q(root / "over"));
  CHECK(r.exit_status == 2);
  CHECK(r.output.find("is the same file as --data") != std::string::npos);
}
