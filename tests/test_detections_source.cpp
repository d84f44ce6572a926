// The one loader (io/detections_source.hpp) and the match cache
// (io/match_cache.hpp): a raw source reads into the devkit's matches and
// figures (tests/golden/nuscenes), into the same bits as the detections file
// calib match writes of it, and the cache serves a load only while its
// inputs and settings are those it was made from.
#include <H5Cpp.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "calib/detection_metrics.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/match_cache.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/sha256.hpp"
#include "nuscenes_fixture.hpp"
#include "support.hpp"

using nlohmann::json;
namespace fs = std::filesystem;
namespace io = calib::io;

namespace {

fs::path Fixture(const std::string& name, const char* kind) {
  return calib::test::NuScenesFixtureDir() / (name + "." + kind + ".json");
}

bool Near(double actual, const json& expected) {
  if (expected.is_null()) return std::isnan(actual);
  return std::fabs(actual - expected.get<double>()) <= 1e-9;
}

template <typename A>
bool SameBits(const A& x, const A& y) {
  return x.size() == y.size() &&
         std::memcmp(x.data(), y.data(), sizeof(typename A::Scalar) * static_cast<size_t>(x.size())) == 0;
}
template <typename A>
bool SameBits(const std::optional<A>& x, const std::optional<A>& y) {
  return x.has_value() == y.has_value() && (!x || SameBits(*x, *y));
}

// Every dataset and every array of the truth, bit for bit.
void CheckSameLoad(const io::LoadedDetections& a, const io::LoadedDetections& b) {
  const calib::Detections &x = a.detections, &y = b.detections;
  CHECK(x.class_names == y.class_names);
  CHECK(SameBits(x.sample, y.sample));
  CHECK(SameBits(x.label, y.label));
  CHECK(SameBits(x.logit, y.logit));
  CHECK(SameBits(x.matched, y.matched));
  CHECK(SameBits(x.center_dist, y.center_dist));
  CHECK(SameBits(x.ego_dist, y.ego_dist));
  CHECK(SameBits(x.density, y.density));
  CHECK(SameBits(x.z_dens, y.z_dens));
  CHECK(SameBits(x.mean, y.mean));
  CHECK(SameBits(x.var, y.var));
  CHECK(SameBits(x.gt, y.gt));
  CHECK(SameBits(x.prediction_index, y.prediction_index));
  REQUIRE(a.truth.has_value() == b.truth.has_value());
  if (!a.truth) return;
  CHECK(SameBits(a.truth->score, b.truth->score));
  CHECK(SameBits(a.truth->velocity, b.truth->velocity));
  CHECK(SameBits(a.truth->attribute, b.truth->attribute));
  CHECK(SameBits(a.truth->ground_truth.box, b.truth->ground_truth.box));
  CHECK(SameBits(a.truth->ground_truth.sample, b.truth->ground_truth.sample));
  CHECK(SameBits(a.truth->ground_truth.label, b.truth->ground_truth.label));
  CHECK(a.truth->sample_tokens == b.truth->sample_tokens);
}

// The message of the calib::Error `f` throws, which must carry `code`.
template <typename F>
std::string ErrorOf(F&& f, calib::ErrorCode code) {
  try {
    f();
  } catch (const calib::Error& e) {
    CHECK(e.code() == code);
    return e.what();
  }
  FAIL("no error");
  return "";
}

std::string ShaSum(const fs::path& p) {
  const auto r = calib::test::RunShell("sha256sum '" + p.string() + "'");
  REQUIRE(r.exit_status == 0);
  return r.output.substr(0, 64);
}

io::DetectionsSource Source(const fs::path& data, const fs::path& gt = {}, const fs::path& query = {}) {
  io::DetectionsSource s;
  s.data = data;
  s.ground_truth = gt;
  s.query = query;
  return s;
}

io::DetectionsRequest WithTruth() {
  io::DetectionsRequest r;
  r.truth = r.hash = true;
  return r;
}

}  // namespace

TEST_CASE("a raw source loads into the devkit's matches and figures, from either form", "[source][detection]") {
  const fs::path dir = calib::test::TempDir("source_devkit");
  for (const std::string name : {"random_large", "barrier_cone", "class_range", "ties"}) {
    INFO("scenario " << name);
    const auto f = calib::test::LoadNuScenesFixture(name);
    io::DetectionsRequest request = WithTruth();
    request.match.class_range = f.class_range;
    const io::LoadedDetections json_load =
        io::LoadDetections(Source(Fixture(name, "results"), Fixture(name, "gt")), request);
    CHECK(json_load.form == io::SourceForm::kNuScenesJson);
    const calib::Detections& d = json_load.detections;
    const json& expected = f.expected["predictions"];
    Eigen::Index kept = 0;
    for (const auto& e : expected) kept += e["kept"].get<bool>();
    REQUIRE(d.size() == kept);
    for (Eigen::Index k = 0; k < d.size(); ++k) {
      const auto i = static_cast<size_t>((*d.prediction_index)(k));
      const json& match = expected[i]["match"]["2.0"];
      REQUIRE((d.matched(k) == 1) == !match.is_null());
      if (!match.is_null()) CHECK(Near(d.center_dist(k), match["distance"]));
    }
    REQUIRE(json_load.truth);
    std::vector<Eigen::Index> rows(static_cast<size_t>(d.size()));
    for (size_t k = 0; k < rows.size(); ++k) rows[k] = static_cast<Eigen::Index>(k);
    std::string absent;
    const auto in = calib::MakeDetectionInput(d, *json_load.truth, rows, calib::Part::kAll, 0.4, name, &absent);
    REQUIRE(in);
    const calib::DetectionQuality q =
        calib::EvaluateDetectionQuality(in->predictions, in->measured_score, in->ground_truth, in->class_names);
    CHECK(Near(q.mean_ap, f.expected["metrics_summary"]["mean_ap"]));
    CHECK(Near(q.nd_score, f.expected["metrics_summary"]["nd_score"]));
    // The HDF5 form of the same boxes loads into the same bits.
    const fs::path h5 = dir / (name + ".h5");
    io::WritePredictionsFile(h5, io::ReadNuScenesJson(Fixture(name, "results"), Fixture(name, "gt")));
    const io::LoadedDetections h5_load = io::LoadDetections(Source(h5), request);
    CHECK(h5_load.form == io::SourceForm::kPredictionsHdf5);
    CheckSameLoad(json_load, h5_load);
  }
}

TEST_CASE("a raw source loads into the same bits as the detections file calib match writes", "[source][cli]") {
  const fs::path dir = calib::test::TempDir("source_same_bits");
  REQUIRE(calib::test::RunCalib("synth --out '" + dir.string() + "' --samples 150 --no-shift --seed 4 --raw")
              .exit_status == 0);
  const fs::path raw = dir / "raw" / "val.h5", matched = dir / "matched.h5";
  const auto m = calib::test::RunCalib("match --pred '" + raw.string() + "' --out '" + matched.string() + "'");
  INFO(m.output);
  REQUIRE(m.exit_status == 0);
  const io::LoadedDetections a = io::LoadDetections(Source(raw), WithTruth());
  const io::LoadedDetections b = io::LoadDetections(Source(matched), WithTruth());
  CHECK(a.form == io::SourceForm::kPredictionsHdf5);
  CHECK(b.form == io::SourceForm::kDetectionsFile);
  CheckSameLoad(a, b);
  // The file's own digest is its sha256; the raw source's names its input.
  CHECK(b.sha256 == ShaSum(matched));
  REQUIRE(a.files.size() == 1);
  CHECK(a.files[0].role == "predictions");
  CHECK(a.files[0].sha256 == ShaSum(raw));
  // A request drops what it does not ask for, from either source.
  io::DetectionsRequest few;
  few.datasets = io::OptionalDatasets::None();
  few.datasets.density = true;
  const io::LoadedDetections c = io::LoadDetections(Source(raw), few);
  CHECK(!c.detections.mean);
  CHECK(!c.detections.var);
  CHECK(!c.detections.ego_dist);
  CHECK(c.detections.density);
  CHECK(!c.truth);
  CHECK(c.sha256.empty());
}

TEST_CASE("the form is told by content, and partners that do not fit the form are usage errors", "[source]") {
  const fs::path dir = calib::test::TempDir("source_forms");
  const calib::RawDetections raw = io::ReadNuScenesJson(Fixture("ties", "results"), Fixture("ties", "gt"));
  const fs::path h5 = dir / "pred.h5", detections = dir / "dets.h5", named_json = dir / "pred.h5.txt";
  io::WritePredictionsFile(h5, raw);
  io::WriteDetections(detections, calib::test::SmallDetections());
  fs::copy_file(Fixture("ties", "results"), named_json);  // a JSON document under another extension
  CHECK(io::DataFormOf(h5) == io::SourceForm::kPredictionsHdf5);
  CHECK(io::DataFormOf(detections) == io::SourceForm::kDetectionsFile);
  CHECK(io::DataFormOf(named_json) == io::SourceForm::kNuScenesJson);
  CHECK(io::DataFormOf(dir / "absent.h5") == io::SourceForm::kDetectionsFile);  // its reader says what is wrong
  using calib::ErrorCode;
  CHECK_THAT(ErrorOf([&] { io::FormOf(Source(detections, Fixture("ties", "gt"))); }, ErrorCode::kUsage),
             Catch::Contains("--gt does not apply here") && Catch::Contains("dets.h5 (--data) is read as a detections file"));
  CHECK_THAT(ErrorOf([&] { io::FormOf(Source(named_json)); }, ErrorCode::kUsage),
             Catch::Contains("--gt: ") && Catch::Contains("is a nuScenes results JSON"));
  CHECK_THAT(ErrorOf([&] { io::FormOf(Source(h5, {}, h5)); }, ErrorCode::kUsage),
             Catch::Contains("--query: only a results JSON names query rows"));
  // A lone HDF5 file is read as a detections file first and, refused for the
  // predictions schema, as predictions: the same load as with its form named.
  CheckSameLoad(io::LoadDetections(Source(h5), WithTruth()),
                io::LoadDetections(Source(h5), io::SourceForm::kPredictionsHdf5, WithTruth()));
  CHECK(io::LoadDetections(Source(detections)).form == io::SourceForm::kDetectionsFile);
  // Any other schema keeps the detections reader's refusal.
  const fs::path other = dir / "other.h5";
  io::WriteDetections(other, calib::test::SmallDetections());
  {
    H5::H5File f(other.string(), H5F_ACC_RDWR);
    f.removeAttr("schema");
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    f.createAttribute("schema", type, H5::DataSpace(H5S_SCALAR)).write(type, std::string("calib.artefact"));
  }
  CHECK_THAT(ErrorOf([&] { io::LoadDetections(Source(other)); }, ErrorCode::kInvalidData),
             Catch::Contains("other.h5: root attribute 'schema': is \"calib.artefact\", not \"calib.detections\""));
  // A results JSON's ground truth must be JSON (the raw reader's rule, through the loader).
  CHECK_THAT(ErrorOf([&] { io::LoadDetections(Source(named_json, h5)); }, ErrorCode::kUsage),
             Catch::Contains("is not JSON"));
  // Invalid data keeps its exit status and names the file.
  const fs::path bad = dir / "bad.results.json";
  std::ifstream in(Fixture("ties", "results"));
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const size_t at = s.find("\"car\"");
  REQUIRE(at != std::string::npos);
  s.replace(at, 5, "\"cart\"");
  std::ofstream(bad) << s;
  CHECK_THAT(ErrorOf([&] { io::LoadDetections(Source(bad, Fixture("ties", "gt"))); }, ErrorCode::kInvalidData),
             Catch::Contains("bad.results.json") && Catch::Contains("cart"));
}

TEST_CASE("a raw source's digest names each input and the match settings", "[source]") {
  const fs::path dir = calib::test::TempDir("source_digest");
  const fs::path results = Fixture("ties", "results"), gt = Fixture("ties", "gt");
  io::DetectionsRequest request;
  request.hash = true;
  const io::LoadedDetections loaded = io::LoadDetections(Source(results, gt), request);
  // The text of docs/choices.md ("One way in"), with sha256sum's digests.
  const std::string text = "calib.detections-source 1\nform nuscenes-json\npredictions " + ShaSum(results) +
                           "\nground_truth " + ShaSum(gt) +
                           "\nmatch_distance 2\nclass_range detection_cvpr_2019\nlogit_clip 9.9999999999999998e-13\n";
  std::ofstream(dir / "digest.txt", std::ios::binary) << text;
  CHECK(loaded.sha256 == ShaSum(dir / "digest.txt"));
  REQUIRE(loaded.files.size() == 2);
  CHECK(loaded.files[1].role == "ground_truth");
  CHECK(loaded.files[1].sha256 == ShaSum(gt));
  // Another distance or class-range setting is another source.
  calib::MatchOptions other;
  other.match_distance = 1.0;
  CHECK(io::SourceDigest(loaded.form, loaded.files, other) != loaded.sha256);
  other = {};
  other.class_range = false;
  CHECK(io::SourceDigest(loaded.form, loaded.files, other) != loaded.sha256);
  const json record = io::SourceRecord(loaded, request.match);
  CHECK(record["form"] == "nuscenes-json");
  CHECK(record["files"][1]["path"] == gt.string());
  CHECK(record["match"]["match_distance"] == 2.0);
  CHECK(record["match"]["class_range"] == "detection_cvpr_2019");
}

TEST_CASE("the match cache serves a load only while its inputs and settings are those it was made of",
          "[source][cache]") {
  const fs::path dir = calib::test::TempDir("source_cache");
  const fs::path results = dir / "r.json", gt = dir / "g.json";
  fs::copy_file(Fixture("random_medium", "results"), results);
  fs::copy_file(Fixture("random_medium", "gt"), gt);
  io::MatchCacheEntry entry;
  entry.file = dir / "matched" / "split.h5";
  fs::create_directories(entry.file.parent_path());
  const io::DetectionsRequest request = WithTruth();
  io::MatchCacheOutcome outcome;
  const io::LoadedDetections fresh = io::LoadDetections(Source(results, gt), request);

  const io::LoadedDetections first = io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(!outcome.used);
  CHECK(outcome.written);
  CHECK(outcome.why == std::vector<std::string>{"no match cached"});
  CHECK(fs::exists(entry.file));
  CHECK(fs::exists(dir / "matched" / "split.json"));
  CheckSameLoad(first, fresh);
  CHECK(first.sha256 == fresh.sha256);

  const io::LoadedDetections second = io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(outcome.used);
  CHECK(!outcome.written);
  CheckSameLoad(second, fresh);
  CHECK(second.sha256 == fresh.sha256);
  CHECK(second.raw_predictions == fresh.raw_predictions);
  CHECK(second.files[0].sha256 == ShaSum(results));

  // Another match setting: matched again, and said why.
  io::DetectionsRequest other = request;
  other.match.match_distance = 1.0;
  io::LoadDetectionsCached(Source(results, gt), other, entry, &outcome);
  CHECK(!outcome.used);
  CHECK(outcome.why == std::vector<std::string>{"match settings changed"});
  // The ground truth changed (one more space keeps the boxes): matched again.
  io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(outcome.used == false);  // the entry now holds the 1 m match
  CHECK(outcome.why == std::vector<std::string>{"match settings changed"});
  std::ofstream(gt, std::ios::app) << " ";
  io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(outcome.why == std::vector<std::string>{"ground truth changed (sha256)"});
  io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(outcome.used);
  // A detections file changed after it was matched is never served.
  {
    std::fstream f(entry.file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-1, std::ios::end);
    f.put('\x5a');
  }
  const io::LoadedDetections third = io::LoadDetectionsCached(Source(results, gt), request, entry, &outcome);
  CHECK(outcome.why == std::vector<std::string>{"the cached detections file changed since it was matched (sha256)"});
  CHECK(outcome.written);
  CHECK(SameBits(third.detections.logit, fresh.detections.logit));
  // Without its record, an entry is not trusted; a read-only cache writes nothing.
  fs::remove(dir / "matched" / "split.json");
  io::MatchCacheEntry read_only = entry;
  read_only.write = false;
  io::LoadDetectionsCached(Source(results, gt), request, read_only, &outcome);
  CHECK(outcome.why == std::vector<std::string>{"no match cached"});
  CHECK(!outcome.written);
  CHECK(!fs::exists(dir / "matched" / "split.json"));
  // A detections file needs no match: read as it is.
  io::LoadDetectionsCached(Source(entry.file), request, entry, &outcome);
  CHECK(!outcome.used);
  CHECK(!outcome.written);
}
