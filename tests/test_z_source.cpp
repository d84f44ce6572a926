// Where z comes from (definitions/z_sources.hpp): the list itself by hand,
// then end to end: a density scored by a model names the model in the
// detections file, a density-aware fit on it records the model's sha256 in
// the artefact and every export, apply refuses a density of another model
// or of none; calib match --density-model scores the queries while
// matching; non-finite queries are refused by match and validate.
#include <H5Cpp.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "calib/definitions/z_sources.hpp"
#include "calib/io/density_model_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/sha256.hpp"
#include "calib/rng.hpp"
#include "density_files.hpp"
#include "density_fixtures.hpp"
#include "nuscenes_fixture.hpp"

using namespace calib;
using namespace calib::density;
using Catch::Matchers::Contains;
using calib::test::RunCalib;
namespace fs = std::filesystem;

namespace {

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// Queries near a per-class centre in 4 dimensions.
RowMatrixXf QueriesFor(const Eigen::ArrayXi& labels, double spread, std::uint64_t seed) {
  Rng rng(seed);
  RowMatrixXf q(labels.size(), 4);
  for (Eigen::Index i = 0; i < labels.size(); ++i)
    for (int j = 0; j < 4; ++j) q(i, j) = static_cast<float>(labels(i) * (j % 2 ? 1 : -1) + spread * rng.Normal());
  return q;
}

// A features file of `classes` classes (numbered where `names` is empty), 100 queries each.
void WriteTraining(const fs::path& path, int classes, std::uint64_t seed, const std::vector<std::string>& names = {}) {
  Eigen::ArrayXi labels(100 * classes);
  for (Eigen::Index i = 0; i < labels.size(); ++i) labels(i) = static_cast<int>(i % classes);
  test::WriteFeatures(path, QueriesFor(labels, 1.0, seed), std::vector<int>(labels.data(), labels.data() + labels.size()),
                      names);
}

}  // namespace

TEST_CASE("the z sources: names, precedence and deviation by hand", "[zsource]") {
  using maps::ZSource;
  CHECK(maps::ZSourceNameList() == "z_dens, density, model");
  for (ZSource s : maps::AllZSources()) CHECK(maps::FindZSource(maps::TraitsOf(s).name) == s);
  CHECK_FALSE(maps::FindZSource("query"));
  // z_dens takes precedence; a density is scored where the file names a model.
  CHECK(maps::ZSourceOfFile(true, true) == ZSource::kGiven);
  CHECK(maps::ZSourceOfFile(false, false) == ZSource::kStandardised);
  CHECK(maps::ZSourceOfFile(false, true) == ZSource::kScored);
  // (0.7 - 0.5) / 0.1 = 2 for the standardising sources; z_dens as given.
  CHECK(maps::Deviation(ZSource::kStandardised, 0.7, 0.5, 0.1) == Approx(2.0).epsilon(1e-12));
  CHECK(maps::Deviation(ZSource::kScored, 0.7, 0.5, 0.1) == Approx(2.0).epsilon(1e-12));
  CHECK(maps::Deviation(ZSource::kGiven, 0.7, 0.5, 0.1) == 0.7);
  CHECK(std::string(maps::TraitsOf(ZSource::kGiven).density_input) == "z_dens");
  CHECK(std::string(maps::TraitsOf(ZSource::kScored).density_input) == "raw");
  CHECK(maps::TraitsOf(ZSource::kScored).records_model);
  CHECK_FALSE(maps::TraitsOf(ZSource::kStandardised).records_model);
}

TEST_CASE("a density scored by a model is fitted, applied and exported with the model's sha256", "[zsource][cli]") {
  const fs::path dir = test::TempDir("z_source_model");
  const Detections d = test::SmallDetections(300);
  WriteTraining(dir / "train.h5", 3, 1, d.class_names);
  const fs::path plain = dir / "plain.h5";
  io::WriteDetections(plain, d);
  test::AddQueries(plain, QueriesFor(d.label, 1.3, 2));
  REQUIRE(RunCalib("density fit --features " + Q(dir / "train.h5") + " --estimator gda --quiet --out " + Q(dir / "gda.h5")).exit_status == 0);
  REQUIRE(RunCalib("density fit --features " + Q(dir / "train.h5") + " --estimator gmm --n-components 2 --seed 3 --quiet --out " +
                   Q(dir / "gmm.h5")).exit_status == 0);
  const std::string sha = io::Sha256OfFile(dir / "gda.h5"), gmm_sha = io::Sha256OfFile(dir / "gmm.h5");
  REQUIRE(sha != gmm_sha);
  const auto score = RunCalib("density score --model " + Q(dir / "gda.h5") + " --data " + Q(plain) + " --out " + Q(dir / "scored.h5"));
  INFO(score.output);
  REQUIRE(score.exit_status == 0);
  CHECK_THAT(score.output, Contains("gda model " + sha));
  REQUIRE(RunCalib("density score --model " + Q(dir / "gmm.h5") + " --data " + Q(plain) + " --out " + Q(dir / "by_gmm.h5") +
                   " --quiet").exit_status == 0);
  const Detections scored = io::ReadDetections(dir / "scored.h5");
  REQUIRE(scored.density_model);
  CHECK(scored.density_model->sha256 == sha);
  CHECK(scored.density_model->estimator == "gda");
  // Only the density-aware fits record it.
  const auto fit = RunCalib("fit --data " + Q(dir / "scored.h5") +
                            " --task cls --method DA-PS --scope global --thresholds 0.1 --quiet --out " + Q(dir / "a.json"));
  INFO(fit.output);
  REQUIRE(fit.exit_status == 0);
  const nlohmann::json a = nlohmann::json::parse(ReadText(dir / "a.json"));
  CHECK(a.at("density_model").at("sha256") == sha);
  CHECK(a.at("density_model").at("estimator") == "gda");
  CHECK(a.at("fits").at(0).at("density_source") == "model");
  REQUIRE(RunCalib("fit --data " + Q(dir / "scored.h5") + " --task cls --method PS --scope global --thresholds 0.1 --quiet --out " +
                   Q(dir / "ps.json")).exit_status == 0);
  CHECK_FALSE(nlohmann::json::parse(ReadText(dir / "ps.json")).contains("density_model"));
  // A density no model scored keeps its old artefact: no density_model, source "density".
  REQUIRE(RunCalib("fit --data " + Q(plain) + " --task cls --method DA-PS --scope global --thresholds 0.1 --quiet --out " +
                   Q(dir / "old.json")).exit_status == 0);
  const nlohmann::json old = nlohmann::json::parse(ReadText(dir / "old.json"));
  CHECK_FALSE(old.contains("density_model"));
  CHECK(old.at("fits").at(0).at("density_source") == "density");

  // Apply: the same model's density, yes; another model's or none's, exit 3.
  CHECK(RunCalib("apply --data " + Q(dir / "scored.h5") + " --artefact " + Q(dir / "a.json") + " --threshold 0.1 --out " + Q(dir / "out.h5")).exit_status == 0);
  const auto other = RunCalib("apply --data " + Q(dir / "by_gmm.h5") + " --artefact " + Q(dir / "a.json") + " --threshold 0.1 --out " + Q(dir / "never.h5"));
  INFO(other.output);
  CHECK(other.exit_status == 3);
  CHECK_THAT(other.output, Contains("by_gmm.h5"));
  CHECK_THAT(other.output, Contains("scored by the gmm model " + gmm_sha));
  CHECK_THAT(other.output, Contains("gda model " + sha));
  const auto none = RunCalib("apply --data " + Q(plain) + " --artefact " + Q(dir / "a.json") + " --threshold 0.1 --out " + Q(dir / "never.h5"));
  INFO(none.output);
  CHECK(none.exit_status == 3);
  CHECK_THAT(none.output, Contains("names no density model"));
  CHECK_FALSE(fs::exists(dir / "never.h5"));

  // Exports carry the fingerprint.
  REQUIRE(RunCalib("export --artefact " + Q(dir / "a.json") + " --format c-header --out " + Q(dir / "a.hpp")).exit_status == 0);
  const std::string header = ReadText(dir / "a.hpp");
  CHECK_THAT(header, Contains("kDensityModelSha256 = \"" + sha + "\""));
  CHECK_THAT(header, Contains("kDensityInput = \"raw\""));
  REQUIRE(RunCalib("export --artefact " + Q(dir / "old.json") + " --format c-header --out " + Q(dir / "old.hpp")).exit_status == 0);
  CHECK(ReadText(dir / "old.hpp").find("kDensityModelSha256") == std::string::npos);

  // An artefact naming source 'model' without a density_model is corrupt.
  nlohmann::json broken = a;
  broken.erase("density_model");
  {
    std::ofstream(dir / "broken.json") << broken.dump();
  }
  const auto corrupt = RunCalib("apply --data " + Q(dir / "scored.h5") + " --artefact " + Q(dir / "broken.json") + " --threshold 0.1 --out " + Q(dir / "never.h5"));
  INFO(corrupt.output);
  CHECK(corrupt.exit_status == 3);
  CHECK_THAT(corrupt.output, Contains("density_source"));
  CHECK_THAT(corrupt.output, Contains("no 'density_model'"));
}

TEST_CASE("calib match --density-model scores the queries of the kept predictions", "[zsource][match][cli]") {
  const fs::path dir = test::TempDir("z_source_match");
  const fs::path fixtures = test::NuScenesFixtureDir();
  RawDetections raw = io::ReadNuScenesJson(fixtures / "random_small.results.json", fixtures / "random_small.gt.json");
  const int classes = static_cast<int>(raw.class_names.size());
  raw.predictions.query = QueriesFor(raw.predictions.label, 1.2, 7);
  io::WritePredictionsFile(dir / "pred.h5", raw);
  WriteTraining(dir / "train.h5", classes, 4);
  REQUIRE(RunCalib("density fit --features " + Q(dir / "train.h5") + " --estimator gda --quiet --out " + Q(dir / "m.h5")).exit_status == 0);
  const auto match = RunCalib("match --pred " + Q(dir / "pred.h5") + " --density-model " + Q(dir / "m.h5") + " --out " + Q(dir / "dets.h5"));
  INFO(match.output);
  REQUIRE(match.exit_status == 0);
  CHECK_THAT(match.output, Contains("density of every query scored by the gda model"));
  const Detections d = io::ReadDetections(dir / "dets.h5");
  REQUIRE(d.density);
  REQUIRE(d.density_model);
  CHECK(d.density_model->sha256 == io::Sha256OfFile(dir / "m.h5"));
  std::vector<std::int64_t> index(static_cast<size_t>(d.size()));
  {
    H5::H5File f((dir / "dets.h5").string(), H5F_ACC_RDONLY);
    f.openDataSet("/detections/prediction_index").read(index.data(), H5::PredType::NATIVE_INT64);
  }
  // The library's density of each kept prediction's own query row.
  const DensityModel model = io::ReadDensityModel(dir / "m.h5");
  RowMatrixXf kept(d.size(), 4);
  for (Eigen::Index i = 0; i < d.size(); ++i) kept.row(i) = raw.predictions.query->row(index[static_cast<size_t>(i)]);
  const std::vector<int> labels(d.label.data(), d.label.data() + d.size());
  const Eigen::VectorXd want = NormalizedDensity(model, FeatureView(kept), labels);
  CHECK((d.density->matrix() - want).cwiseAbs().maxCoeff() == 0.0);
  CHECK(RunCalib("validate " + Q(dir / "dets.h5")).exit_status == 0);

  // Bad input: NaN queries, a model of another dimension, a newer schema, no queries.
  const std::string out = Q(dir / "never.h5");
  RawDetections nan = raw;
  (*nan.predictions.query)(5, 2) = std::numeric_limits<float>::quiet_NaN();
  io::WritePredictionsFile(dir / "nan.h5", nan);
  RawDetections wide = raw;
  wide.predictions.query = QueryArray::Zero(raw.predictions.size(), 6);
  io::WritePredictionsFile(dir / "wide.h5", wide);
  RawDetections bare = raw;
  bare.predictions.query.reset();
  io::WritePredictionsFile(dir / "bare.h5", bare);
  fs::copy_file(dir / "m.h5", dir / "newer.h5");
  {
    H5::H5File f((dir / "newer.h5").string(), H5F_ACC_RDWR);
    f.removeAttr("schema_version");
    const std::int64_t two = 2;
    f.createAttribute("schema_version", H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_INT64, &two);
  }
  struct Case {
    std::string args;
    std::vector<std::string> says;
  };
  const std::vector<Case> cases = {
      {"match --pred " + Q(dir / "nan.h5") + " --out " + out, {"nan.h5", "predictions/query", "row 5", "column 2", "finite"}},
      {"match --pred " + Q(dir / "nan.h5") + " --density-model " + Q(dir / "m.h5") + " --out " + out, {"row 5", "finite"}},
      {"match --pred " + Q(dir / "wide.h5") + " --density-model " + Q(dir / "m.h5") + " --out " + out, {"6 features", "fitted on 4"}},
      {"match --pred " + Q(dir / "pred.h5") + " --density-model " + Q(dir / "newer.h5") + " --out " + out,
       {"newer.h5", "schema_version", "newer than this calib reads"}},
      {"match --pred " + Q(dir / "bare.h5") + " --density-model " + Q(dir / "m.h5") + " --out " + out,
       {"'/predictions/query'", "is missing"}},
  };
  for (const Case& c : cases) {
    const auto r = RunCalib(c.args);
    INFO(c.args << "\n" << r.output);
    CHECK(r.exit_status == 3);
    for (const auto& part : c.says) CHECK_THAT(r.output, Contains(part));
    CHECK_FALSE(fs::exists(dir / "never.h5"));
  }
}

TEST_CASE("calib validate refuses a non-finite query", "[zsource][cli]") {
  const fs::path dir = test::TempDir("z_source_validate");
  const Detections d = test::SmallDetections(50);
  io::WriteDetections(dir / "ok.h5", d);
  test::AddQueries(dir / "ok.h5", QueriesFor(d.label, 1.0, 1));
  const auto ok = RunCalib("validate " + Q(dir / "ok.h5"));
  INFO(ok.output);
  CHECK(ok.exit_status == 0);
  CHECK_THAT(ok.output, Contains("query [50, 4]"));
  RowMatrixXf q = QueriesFor(d.label, 1.0, 1);
  q(17, 1) = std::numeric_limits<float>::infinity();
  io::WriteDetections(dir / "inf.h5", d);
  test::AddQueries(dir / "inf.h5", q);
  const auto bad = RunCalib("validate " + Q(dir / "inf.h5"));
  INFO(bad.output);
  CHECK(bad.exit_status == 3);
  CHECK_THAT(bad.output, Contains("inf.h5: dataset '/detections/query', row 17, column 1"));
}

TEST_CASE("calib match --density-model on a results JSON scores the --query rows its query_index names", "[zsource][match][cli]") {
  const fs::path dir = test::TempDir("z_source_match_json");
  const fs::path fixtures = test::NuScenesFixtureDir();
  // Box k takes query row 7 - k of an [8, 4] /query.
  std::string results = ReadText(fixtures / "ties.results.json");
  int k = 0;
  for (size_t at = results.find(R"("sample_token")"); at != std::string::npos; at = results.find(R"("sample_token")", at + 20)) {
    const std::string key = R"("query_index": )" + std::to_string(7 - k) + ", ";
    results.insert(at, key);
    at += key.size();
    ++k;
  }
  REQUIRE(k == 8);
  std::ofstream(dir / "q.results.json") << results;
  const auto write_query = [&](const fs::path& path, const RowMatrixXf& q) {
    H5::H5File f(path.string(), H5F_ACC_TRUNC);
    test::WriteMatrix(f, "/query", q);
  };
  RowMatrixXf q(8, 4);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 4; ++j) q(i, j) = static_cast<float>(0.25 * i - 0.5 * j);
  write_query(dir / "query.h5", q);
  RowMatrixXf bad = q;
  bad(6, 1) = std::numeric_limits<float>::quiet_NaN();
  write_query(dir / "nan.h5", bad);
  WriteTraining(dir / "train.h5", 10, 9);
  REQUIRE(RunCalib("density fit --features " + Q(dir / "train.h5") + " --estimator gda --quiet --out " + Q(dir / "m.h5")).exit_status == 0);
  const std::string base = "match --pred " + Q(dir / "q.results.json") + " --gt " + Q(fixtures / "ties.gt.json") +
                           " --density-model " + Q(dir / "m.h5");
  const auto nan = RunCalib(base + " --query " + Q(dir / "nan.h5") + " --out " + Q(dir / "never.h5"));
  INFO(nan.output);
  CHECK(nan.exit_status == 3);
  CHECK_THAT(nan.output, Contains("nan.h5: dataset '/query', row 6"));
  CHECK_THAT(nan.output, Contains("column 1"));
  CHECK_FALSE(fs::exists(dir / "never.h5"));
  const auto ok = RunCalib(base + " --query " + Q(dir / "query.h5") + " --out " + Q(dir / "dets.h5"));
  INFO(ok.output);
  REQUIRE(ok.exit_status == 0);
  const Detections d = io::ReadDetections(dir / "dets.h5");
  REQUIRE(d.density);
  REQUIRE(d.density_model);
  // Each kept box's density is the library's on its own /detections/query row.
  const io::QueryFeatures own = io::ReadDetectionQueries(dir / "dets.h5", d.size(), std::nullopt);
  const std::vector<int> labels(d.label.data(), d.label.data() + d.size());
  CHECK((d.density->matrix() - NormalizedDensity(io::ReadDensityModel(dir / "m.h5"), own.queries, labels)).cwiseAbs().maxCoeff() == 0.0);
}
