// calib density fit | score end to end: the model the command writes scores
// a detections file with the library's values, in place or into a copy;
// bad input gets exit 3 (data) or 2 (flags) naming the file, dataset and
// row, and nothing at --out.
#include <catch2/catch.hpp>

#include "calib/io/density_model_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/sha256.hpp"
#include "density_files.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using Catch::Matchers::Contains;
using calib::test::RunCalib;

namespace {

std::string Q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// Queries near a per-class centre in 4 dimensions.
RowMatrixXf QueriesFor(const Eigen::ArrayXi& labels, double spread, std::uint64_t seed) {
  Rng rng(seed);
  RowMatrixXf q(labels.size(), 4);
  for (Eigen::Index i = 0; i < labels.size(); ++i)
    for (int j = 0; j < 4; ++j) q(i, j) = static_cast<float>(2.0 * labels(i) * (j % 2 ? 1 : -1) + spread * rng.Normal());
  return q;
}

struct Setup {
  std::filesystem::path dir, train, dets;
  Detections d;
  explicit Setup(const std::string& name) : dir(test::TempDir(name)) {
    train = dir / "train.h5";
    dets = dir / "dets.h5";
    d = test::SmallDetections(300);
    Eigen::ArrayXi train_labels(900);
    for (int i = 0; i < 900; ++i) train_labels(i) = i % 3;
    test::WriteFeatures(train, QueriesFor(train_labels, 1.0, 1),
                        std::vector<int>(train_labels.data(), train_labels.data() + 900), d.class_names);
    io::WriteDetections(dets, d);
    test::AddQueries(dets, QueriesFor(d.label, 1.3, 2));
  }
};

}  // namespace

TEST_CASE("density fit and score write the library's density into a copy and in place", "[density][cli]") {
  const Setup s("cli_density_e2e");
  const auto fit = RunCalib("density fit --features " + Q(s.train) + " --estimator gda --out " + Q(s.dir / "m.h5"));
  INFO(fit.output);
  REQUIRE(fit.exit_status == 0);
  CHECK_THAT(fit.output, Contains("3 classes, D = 4, 900 queries"));
  const auto score = RunCalib("density score --model " + Q(s.dir / "m.h5") + " --data " + Q(s.dets) + " --out " + Q(s.dir / "out.h5"));
  INFO(score.output);
  REQUIRE(score.exit_status == 0);
  // The values are the library's on the same arrays.
  const DensityModel model = io::ReadDensityModel(s.dir / "m.h5");
  CHECK(model.input.sha256 == io::Sha256OfFile(s.train));
  CHECK(model.input.rows == 900);
  const io::QueryFeatures q = io::ReadDetectionQueries(s.dets, 300, std::nullopt);
  const std::vector<int> labels(s.d.label.data(), s.d.label.data() + 300);
  const Eigen::VectorXd want = NormalizedDensity(model, q.queries, labels);
  const Detections out = io::ReadDetections(s.dir / "out.h5");
  REQUIRE(out.density);
  CHECK((out.density->matrix() - want).cwiseAbs().maxCoeff() == 0.0);
  CHECK(want.minCoeff() >= 0.0);
  CHECK(want.maxCoeff() <= 1.0);
  CHECK(want.mean() > 0.2);
  CHECK(RunCalib("validate " + Q(s.dir / "out.h5")).exit_status == 0);
  // A density-aware fit runs on it.
  CHECK(RunCalib("fit --data " + Q(s.dir / "out.h5") + " --task cls --method DA-PS --scope global --thresholds 0.1 --quiet --out " +
                 Q(s.dir / "a.json")).exit_status == 0);
  // In place: --out equal to --data.
  const auto in_place = RunCalib("density score --model " + Q(s.dir / "m.h5") + " --data " + Q(s.dir / "out.h5") + " --out " + Q(s.dir / "out.h5"));
  CHECK(in_place.exit_status == 0);
  const Detections again = io::ReadDetections(s.dir / "out.h5");
  CHECK((again.density->matrix() - want).cwiseAbs().maxCoeff() == 0.0);
  CHECK((again.logit == s.d.logit).all());
}

TEST_CASE("density score aligns a features file by prediction_index and drops a stale z_dens", "[density][cli]") {
  const Setup s("cli_density_features");
  REQUIRE(RunCalib("density fit --features " + Q(s.train) + " --estimator gmm --n-components 2 --seed 5 --quiet --out " +
                   Q(s.dir / "m.h5")).exit_status == 0);
  // Predictions' queries in reverse order, 5 more rows than detections.
  const io::QueryFeatures own = io::ReadDetectionQueries(s.dets, 300, std::nullopt);
  RowMatrixXf predictions(305, 4);
  std::vector<std::int64_t> index(300);
  for (int i = 0; i < 300; ++i) {
    index[static_cast<size_t>(i)] = 304 - i;
    for (int j = 0; j < 4; ++j) predictions(304 - i, j) = static_cast<float>(own.queries.at(i, j));
  }
  for (int r = 0; r < 5; ++r) predictions.row(r).setZero();
  {
    H5::H5File f((s.dir / "pred.h5").string(), H5F_ACC_TRUNC);
    f.createGroup("predictions");
    test::WriteMatrix(f, "/predictions/query", predictions);
  }
  Detections with_z = s.d;
  with_z.z_dens = Eigen::ArrayXd::Zero(300);
  io::WriteDetections(s.dets, with_z);
  test::AddPredictionIndex(s.dets, index);
  const auto by_index = RunCalib("density score --model " + Q(s.dir / "m.h5") + " --data " + Q(s.dets) +
                                 " --features " + Q(s.dir / "pred.h5") + " --out " + Q(s.dir / "out.h5"));
  INFO(by_index.output);
  REQUIRE(by_index.exit_status == 0);
  CHECK_THAT(by_index.output, Contains("removed /detections/z_dens"));
  const Detections out = io::ReadDetections(s.dir / "out.h5");
  CHECK_FALSE(out.z_dens);
  const DensityModel model = io::ReadDensityModel(s.dir / "m.h5");
  const std::vector<int> labels(s.d.label.data(), s.d.label.data() + 300);
  CHECK((out.density->matrix() - NormalizedDensity(model, own.queries, labels)).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("density fit and score refuse bad input with its exit status and write nothing", "[density][cli]") {
  const Setup s("cli_density_refusals");
  const std::string m = Q(s.dir / "m.h5");
  REQUIRE(RunCalib("density fit --features " + Q(s.train) + " --estimator gda --quiet --out " + m).exit_status == 0);
  struct Case {
    std::string args;
    int status;
    std::vector<std::string> says;
  };
  // A file with a query that is not finite, one of 5 features, one with
  // other classes, and a model of a newer schema.
  const auto nan_dets = s.dir / "nan.h5", wide = s.dir / "wide.h5", other = s.dir / "other.h5";
  io::WriteDetections(nan_dets, s.d);
  RowMatrixXf q = QueriesFor(s.d.label, 1.0, 3);
  q(41, 3) = std::numeric_limits<float>::quiet_NaN();
  test::AddQueries(nan_dets, q);
  io::WriteDetections(wide, s.d);
  test::AddQueries(wide, RowMatrixXf::Zero(300, 5));
  Detections renamed = s.d;
  renamed.class_names = {"car", "truck", "van"};
  io::WriteDetections(other, renamed);
  test::AddQueries(other, QueriesFor(s.d.label, 1.0, 3));
  std::filesystem::copy_file(s.dir / "m.h5", s.dir / "newer.h5");
  {
    H5::H5File f((s.dir / "newer.h5").string(), H5F_ACC_RDWR);
    f.removeAttr("schema_version");
    const std::int64_t two = 2;
    f.createAttribute("schema_version", H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR)).write(H5::PredType::NATIVE_INT64, &two);
  }
  const std::string out = Q(s.dir / "never.h5");
  const std::vector<Case> cases = {
      {"density fit --features " + Q(s.train) + " --estimator knn --out " + out, 2, {"--estimator knn", "gda, gmm, flow"}},
      {"density fit --features " + Q(s.train) + " --estimator gda --epochs 3 --out " + out, 2, {"--epochs does not apply here"}},
      {"density fit --features " + Q(s.train) + " --estimator gmm --n-components 0 --out " + out, 2, {"--n-components", "[1, 1000]"}},
      {"density fit --features " + Q(s.dir / "none.h5") + " --estimator gda --out " + out, 3, {"none.h5: cannot open"}},
      {"density fit --features " + Q(s.train) + " --estimator gmm --reg-covar 0x1p-3 --out " + out, 2,
       {"--reg-covar: '0x1p-3' is not a plain decimal number"}},
      {"density fit --features " + Q(s.train) + " --estimator gmm --tol '' --out " + out, 2, {"--tol has an empty value"}},
      {"density fit --features " + Q(s.train) + " --estimator gda --quiet --quiet --out " + out, 2, {"--quiet is given 2 times"}},
      {"density fit --features " + Q(s.train) + " --estimator gda --out " + Q(s.train), 2, {"--out", "--features"}},
      {"density score --model " + Q(s.dir / "newer.h5") + " --data " + Q(s.dets) + " --out " + out, 3,
       {"newer.h5", "schema_version", "newer than this calib reads"}},
      {"density score --model " + m + " --data " + Q(nan_dets) + " --out " + out, 3,
       {"nan.h5: dataset '/detections/query', row 41, column 3", "finite"}},
      {"density score --model " + m + " --data " + Q(wide) + " --out " + out, 3, {"wide.h5", "5 features", "fitted on 4"}},
      {"density score --model " + m + " --data " + Q(other) + " --out " + out, 3, {"other.h5: root attribute 'class_names'"}},
      {"density score --model " + m + " --data " + Q(s.dets) + " --out " + m, 2, {"--out", "--model"}},
  };
  for (const Case& c : cases) {
    const auto r = RunCalib(c.args);
    INFO(c.args << "\n" << r.output);
    CHECK(r.exit_status == c.status);
    for (const auto& part : c.says) CHECK_THAT(r.output, Contains(part));
    CHECK_FALSE(std::filesystem::exists(s.dir / "never.h5"));
  }
}

TEST_CASE("hostile HDF5 files as features or density models give exit 3 naming them", "[density][cli][hostile]") {
  // The hang reproducers cost one stall limit per command (4 s, as the
  // detections reader's hostile test allows).
  setenv(io::kPreflightStallVariable, "4", 1);
  const Setup s("cli_density_hostile");
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(CALIB_HOSTILE_DIR) + "/hdf5")) {
    if (entry.path().extension() == ".h5") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 9);
  const std::string out = Q(s.dir / "never.h5");
  for (const auto& file : files) {
    for (const std::string& command :
         {"density fit --features " + Q(file) + " --estimator gda --out " + out,
          "density score --model " + Q(file) + " --data " + Q(s.dets) + " --out " + out}) {
      const auto r = RunCalib(command);
      INFO(command << "\n" << r.output);
      CHECK(r.exit_status == 3);
      CHECK_THAT(r.output, Contains(file.string() + ": "));
      CHECK_FALSE(std::filesystem::exists(s.dir / "never.h5"));
    }
  }
  unsetenv(io::kPreflightStallVariable);
}
