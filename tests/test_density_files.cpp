// The density model file and the features readers (io/): a model read back
// scores with the same bits; files of another schema or a newer version,
// and features files with missing or misshapen datasets, are refused with
// the file, dataset and rule named.
#include <catch2/catch.hpp>

#include "calib/error.hpp"
#include "calib/io/density_model_file.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/sha256.hpp"
#include "density_files.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using Catch::Matchers::Contains;

namespace {

struct Train {
  RowMatrixXf x;
  std::vector<int> labels;
};

Train Clusters(int n, int d, int classes, std::uint64_t seed = 2) {
  Rng rng(seed);
  Train t{RowMatrixXf(n, d), std::vector<int>(static_cast<size_t>(n))};
  for (int i = 0; i < n; ++i) {
    const int c = i % classes;
    t.labels[static_cast<size_t>(i)] = c;
    for (int j = 0; j < d; ++j) t.x(i, j) = static_cast<float>(3.0 * c + (j + 1) * rng.Normal());
  }
  return t;
}

template <typename F>
void CheckInvalid(F f, const std::vector<std::string>& parts) {
  try {
    f();
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    for (const auto& p : parts) CHECK_THAT(std::string(e.what()), Contains(p));
  }
}

void SetRootAttribute(const std::filesystem::path& path, const char* name, std::int64_t value) {
  H5::H5File f(path.string(), H5F_ACC_RDWR);
  f.removeAttr(name);
  f.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_INT64, &value);
}

}  // namespace

TEST_CASE("a model file read back scores with the same bits (gda, gmm, flow, fallback)", "[density][io]") {
  const auto dir = test::TempDir("density_model_roundtrip");
  const Train t = Clusters(400, 5, 3);
  std::vector<int> labels = t.labels;
  labels[0] = 3;  // class 3: one query, so it falls back to the pooled fit
  const std::vector<std::pair<std::string, density::DensityFitRequest>> cases = {
      {"gda", test::Request("gda", {}, 1)},
      {"gmm", test::Request("gmm", {{"n_components", "2"}}, 2)},
      {"flow", test::Request("flow", {{"blocks", "3"}, {"epochs", "2"}, {"hidden", "8"}}, 3)}};
  for (const auto& [name, request] : cases) {
    DYNAMIC_SECTION(name) {
      auto r = request;
      r.class_names = {"car", "truck", "bus", "cone"};
      DensityModel m = FitDensityModel(FeatureView(t.x), labels, r);
      m.input = {"train.h5", "ab12", 400};
      REQUIRE(m.classes[3].fallback);
      const auto path = dir / (name + ".h5");
      io::WriteDensityModel(path, m);
      const DensityModel back = io::ReadDensityModel(path);
      CHECK(back.estimator == m.estimator);
      CHECK(back.settings == m.settings);
      CHECK(back.seed == m.seed);
      CHECK(back.class_names == m.class_names);
      CHECK(back.input.sha256 == "ab12");
      CHECK(back.input.rows == 400);
      REQUIRE(back.classes.size() == 4);
      CHECK(back.classes[3].fallback);
      for (size_t c = 0; c < 4; ++c) {
        CHECK(back.classes[c].quantiles.lo == m.classes[c].quantiles.lo);
        CHECK(back.classes[c].log_prior == m.classes[c].log_prior);
        CHECK(back.classes[c].notes.size() == m.classes[c].notes.size());
      }
      const RowMatrixXd a = ClassLogDensities(m, FeatureView(t.x));
      const RowMatrixXd b = ClassLogDensities(back, FeatureView(t.x));
      CHECK((a.array() == b.array()).all());
      // The same bytes when written again (no timestamps).
      io::WriteDensityModel(dir / (name + "_again.h5"), back);
      CHECK(io::Sha256OfFile(path) == io::Sha256OfFile(dir / (name + "_again.h5")));
    }
  }
}

TEST_CASE("model files of another schema, a newer version or with parts missing are refused", "[density][io]") {
  const auto dir = test::TempDir("density_model_refused");
  const Train t = Clusters(300, 3, 2);
  DensityModel m = FitDensityModel(FeatureView(t.x), t.labels, test::Request("gda"));
  const auto path = dir / "m.h5";
  io::WriteDensityModel(path, m);
  SetRootAttribute(path, "schema_version", 2);
  CheckInvalid([&] { io::ReadDensityModel(path); },
               {"m.h5", "root attribute 'schema_version'", "is 2, newer than this calib reads (1); upgrade calib"});
  io::WriteDensityModel(path, m);
  {
    H5::H5File f(path.string(), H5F_ACC_RDWR);
    f.removeAttr("schema");
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    const char* other = "calib.artefact";
    f.createAttribute("schema", type, H5::DataSpace(H5S_SCALAR)).write(type, &other);
  }
  CheckInvalid([&] { io::ReadDensityModel(path); }, {"is \"calib.artefact\"", "not a density model"});
  io::WriteDensityModel(path, m);
  {
    H5::H5File f(path.string(), H5F_ACC_RDWR);
    f.unlink("/classes/1/parameters/covariances");
  }
  CheckInvalid([&] { io::ReadDensityModel(path); }, {"/classes/1/parameters", "array 'covariances' is missing"});
  io::WriteDensityModel(path, m);
  {
    H5::H5File f(path.string(), H5F_ACC_RDWR);
    f.openGroup("/settings").removeAttr("jitter_scope");
  }
  CheckInvalid([&] { io::ReadDensityModel(path); }, {"attribute 'jitter_scope' of '/settings'", "is missing"});
  // A truncated model (a copy cut in half) is refused, naming the file.
  io::WriteDensityModel(path, m);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  CheckInvalid([&] { io::ReadDensityModel(path); }, {"m.h5"});
  // A features file is not a model.
  test::WriteFeatures(dir / "f.h5", t.x, t.labels);
  CheckInvalid([&] { io::ReadDensityModel(dir / "f.h5"); }, {"f.h5", "root attribute 'schema' is missing"});
}

TEST_CASE("features files: the datasets' presence, shapes and types are checked", "[density][io]") {
  const auto dir = test::TempDir("density_features");
  const Train t = Clusters(50, 4, 2);
  const auto path = dir / "train.h5";
  test::WriteFeatures(path, t.x, t.labels, {"car", "truck"});
  const io::QueryFeatures f = io::ReadTrainingFeatures(path);
  CHECK(f.queries.rows() == 50);
  CHECK(f.queries.cols() == 4);
  CHECK(f.queries.at(7, 2) == static_cast<double>(t.x(7, 2)));
  CHECK(f.labels == t.labels);
  CHECK(f.class_names == std::vector<std::string>{"car", "truck"});
  {
    H5::H5File h(path.string(), H5F_ACC_RDWR);
    h.unlink("/features/label");
  }
  CheckInvalid([&] { io::ReadTrainingFeatures(path); }, {"train.h5: dataset '/features/label' is missing"});
  test::WriteFeatures(path, t.x, t.labels);
  {
    H5::H5File h(path.string(), H5F_ACC_RDWR);
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    const char* names[4] = {"a", "b", "c", "d"};
    const hsize_t dims[2] = {2, 2};
    h.createAttribute("class_names", type, H5::DataSpace(2, dims)).write(type, names);
  }
  CheckInvalid([&] { io::ReadTrainingFeatures(path); }, {"root attribute 'class_names' must be a list of strings (one dimension)"});
  std::vector<int> short_labels(t.labels.begin(), t.labels.end() - 1);
  test::WriteFeatures(path, t.x, short_labels);
  CheckInvalid([&] { io::ReadTrainingFeatures(path); }, {"'/features/label' has 49 rows but there are 50 queries"});
  {
    H5::H5File h(path.string(), H5F_ACC_TRUNC);
    h.createGroup("features");
    test::WriteVector(h, "/features/query", std::vector<float>(10, 1.0f), H5::PredType::IEEE_F32LE, H5::PredType::NATIVE_FLOAT);
    test::WriteVector(h, "/features/label", std::vector<int>(10, 0), H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  }
  CheckInvalid([&] { io::ReadTrainingFeatures(path); }, {"'/features/query' must be two-dimensional, [N, D]"});
  {
    std::FILE* junk = std::fopen(path.string().c_str(), "w");
    std::fputs("not hdf5", junk);
    std::fclose(junk);
  }
  CheckInvalid([&] { io::ReadTrainingFeatures(path); }, {"train.h5: cannot open as an HDF5 file"});
  CheckInvalid([&] { io::ReadTrainingFeatures(dir); }, {"is not a regular file"});
}

TEST_CASE("detection queries: own dataset, or a features file by prediction_index", "[density][io]") {
  const auto dir = test::TempDir("density_detection_queries");
  const Detections d = test::SmallDetections(6);
  const auto dets = dir / "dets.h5";
  io::WriteDetections(dets, d);
  CheckInvalid([&] { io::ReadDetectionQueries(dets, 6, std::nullopt); },
               {"dets.h5: dataset '/detections/query' is missing", "--features"});
  const Train t = Clusters(9, 3, 2);
  test::WriteFeatures(dir / "q.h5", t.x, t.labels);
  CheckInvalid([&] { io::ReadDetectionQueries(dets, 6, dir / "q.h5"); },
               {"'/detections/prediction_index' is missing", "calib match writes it"});
  test::AddPredictionIndex(dets, {8, 0, 3, 3, 1, 2});
  const io::QueryFeatures q = io::ReadDetectionQueries(dets, 6, dir / "q.h5");
  REQUIRE(q.queries.rows() == 6);
  CHECK(q.queries.at(0, 1) == static_cast<double>(t.x(8, 1)));
  CHECK(q.queries.at(3, 2) == static_cast<double>(t.x(3, 2)));
  CHECK(q.queries.at(5, 0) == static_cast<double>(t.x(2, 0)));
  io::WriteDetections(dets, d);
  test::AddPredictionIndex(dets, {8, 0, 3, 9, 1, 2});
  CheckInvalid([&] { io::ReadDetectionQueries(dets, 6, dir / "q.h5"); },
               {"'/detections/prediction_index', row 3: prediction 9 is outside [0, 9)"});
  io::WriteDetections(dets, d);
  test::AddQueries(dets, t.x.topRows(5));
  CheckInvalid([&] { io::ReadDetectionQueries(dets, 6, std::nullopt); },
               {"'/detections/query' has 5 rows but the file has 6 detections"});
}
