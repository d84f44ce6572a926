// calib synth --query-features / --query-dim (issue 28 item 5): the files
// without the flags are byte for byte what they were; with them every
// split carries its queries, the training true positives a features file,
// the same seed the same bits; queries of lower density lie farther from
// the training manifold, so a gda model scores the shifted splits lower.
#include <catch2/catch.hpp>
#include <map>
#include <nlohmann/json.hpp>

#include "calib/density/model.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/sha256.hpp"
#include "calib/simulate.hpp"
#include "calib/simulate_queries.hpp"
#include "support.hpp"

using namespace calib;
using Catch::Matchers::Contains;
using calib::test::RunCalib;
namespace fs = std::filesystem;

namespace {

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

}  // namespace

TEST_CASE("synth's query features: the old files unchanged, the new ones complete and seeded", "[simulate][density][cli]") {
  const fs::path dir = test::TempDir("synth_queries");
  const std::string small = " --samples 40 --shift-samples 30 --seed 3";
  REQUIRE(RunCalib("synth --out " + Q(dir / "plain") + small + " --raw").exit_status == 0);
  const auto with = RunCalib("synth --out " + Q(dir / "q") + small + " --raw --query-features");
  INFO(with.output);
  REQUIRE(with.exit_status == 0);
  CHECK_THAT(with.output, Contains("true positives, D = 32"));
  REQUIRE(RunCalib("synth --out " + Q(dir / "again") + small + " --raw --query-features").exit_status == 0);
  REQUIRE(RunCalib("synth --out " + Q(dir / "wide") + small + " --no-shift --query-dim 256").exit_status == 0);

  // Without the flag nothing carries a query; with it, every other dataset is the same.
  for (const std::string name : {"val.h5", "shift/snow-3.h5", "shift/fog-1.h5"}) {
    INFO(name);
    const Detections plain = io::ReadDetections(dir / "plain" / name), q = io::ReadDetections(dir / "q" / name);
    CHECK(io::Sha256OfFile(dir / "q" / name) == io::Sha256OfFile(dir / "again" / name));
    CHECK((plain.logit == q.logit).all());
    CHECK((*plain.density == *q.density).all());
    CHECK((plain.label == q.label).all());
    CHECK_FALSE(io::ReadOwnQueries(dir / "plain" / name, plain.size()));
    const auto query = io::ReadOwnQueries(dir / "q" / name, q.size());
    REQUIRE(query);
    CHECK(query->queries.rows() == q.size());
    CHECK(query->queries.cols() == 32);
  }
  // The files are those SimulateSplit gives, which the flag does not touch.
  SimulationOptions o;
  o.samples = 40;
  o.shift_samples = 30;
  o.seed = 3;
  const Detections direct = SimulateSplit(o, 0, 3);
  CHECK((direct.logit.cast<float>() == io::ReadDetections(dir / "plain" / "shift/snow-3.h5").logit.cast<float>()).all());
  // Raw predictions carry their queries too.
  const RawDetections raw = io::ReadPredictionsFile(dir / "q" / "raw" / "val.h5").raw;
  REQUIRE(raw.predictions.query);
  CHECK(raw.predictions.query->rows() == raw.predictions.size());
  CHECK_FALSE(io::ReadPredictionsFile(dir / "plain" / "raw" / "val.h5").raw.predictions.query);
  CHECK(io::Sha256OfFile(dir / "q" / "raw" / "val.h5") == io::Sha256OfFile(dir / "again" / "raw" / "val.h5"));
  // The training features: the training split's true positives.
  const io::QueryFeatures train = io::ReadTrainingFeatures(dir / "q" / "features" / "train.h5");
  const Detections training = SimulateTrainingSplit(o);
  CHECK(train.queries.rows() == training.matched.cast<Eigen::Index>().sum());
  CHECK(train.queries.cols() == 32);
  CHECK(io::Sha256OfFile(dir / "q" / "features" / "train.h5") == io::Sha256OfFile(dir / "again" / "features" / "train.h5"));
  CHECK(io::ReadTrainingFeatures(dir / "wide" / "features" / "train.h5").queries.cols() == 256);
  // Usage: a dimension out of range.
  const auto bad = RunCalib("synth --out " + Q(dir / "bad") + small + " --query-dim 0");
  CHECK(bad.exit_status == 2);
  CHECK_THAT(bad.output, Contains("--query-dim"));
}

TEST_CASE("simulated queries of lower density lie farther from their class's manifold", "[simulate][density]") {
  // 4000 queries of one class at density 0.8 and at 0.4 (32 dimensions):
  // the mean squared distance from the class mean grows with the noise
  // (0.35 + 0.9 (1 - q))^2 per dimension and the drift 2.5 (0.7 - q).
  const int n = 4000, dim = 32;
  Eigen::ArrayXi label = Eigen::ArrayXi::Constant(n, 3);
  const QueryArray high = SimulateQueries(label, Eigen::ArrayXd::Constant(n, 0.8), dim, 1, 7);
  const QueryArray low = SimulateQueries(label, Eigen::ArrayXd::Constant(n, 0.4), dim, 1, 7);
  const Eigen::RowVectorXf centre = high.colwise().mean().matrix();
  const double spread_high = (high.matrix().rowwise() - centre).rowwise().squaredNorm().mean();
  const double spread_low = (low.matrix().rowwise() - centre).rowwise().squaredNorm().mean();
  // By hand: manifold terms 1 + 0.64 + 0.64 * 2 = 2.92; noise 32 sigma^2;
  // drift (2.5 * 0.3)^2 = 0.5625 at 0.4 (its mean offset from `centre`).
  const double want_high = 2.92 + dim * 0.53 * 0.53, want_low = 2.92 + dim * 0.89 * 0.89 + 0.5625;
  CHECK(spread_high == Approx(want_high).epsilon(0.05));
  CHECK(spread_low == Approx(want_low).epsilon(0.05));
}

TEST_CASE("end to end: features -> gda density -> DA-PS and DA-IR beat PS and IR on the severity-3 splits", "[density][e2e][cli]") {
  // 1500 validation frames, 500 per shifted split (seed 1): the density of
  // each split is scored from its queries by a gda model of the training
  // true positives, the four calibrators fitted on the scored validation
  // split (calibration part, threshold 0.1) and evaluated on each
  // severity-3 split. Measured (2026-12-22): mean D-ECE PS 10.44, DA-PS 9.44,
  // IR 10.32, DA-IR 8.56 %, the density-aware method lower on all 8 splits.
  // Stated margins: DA-PS at least 0.5 and DA-IR at least 0.8 points below
  // their naive methods on average, and lower on at least 7 of the 8 splits.
  const fs::path dir = test::TempDir("synth_queries_e2e");
  REQUIRE(RunCalib("synth --out " + Q(dir) + " --samples 1500 --shift-samples 500 --query-features").exit_status == 0);
  REQUIRE(RunCalib("density fit --features " + Q(dir / "features" / "train.h5") + " --estimator gda --quiet --out " +
                   Q(dir / "gda.h5")).exit_status == 0);
  auto score = [&](const fs::path& split) {
    const auto r = RunCalib("density score --model " + Q(dir / "gda.h5") + " --data " + Q(split) + " --out " + Q(split) + " --quiet");
    INFO(r.output);
    REQUIRE(r.exit_status == 0);
  };
  score(dir / "val.h5");
  const std::vector<std::string> methods = {"PS", "DA-PS", "IR", "DA-IR"};
  for (const auto& m : methods) {
    REQUIRE(RunCalib("fit --data " + Q(dir / "val.h5") + " --task cls --method " + m +
                     " --scope global --thresholds 0.1 --quiet --out " + Q(dir / (m + ".json"))).exit_status == 0);
  }
  std::map<std::string, double> mean;
  int ps_wins = 0, ir_wins = 0;
  for (const auto& c : Corruptions()) {
    const fs::path split = dir / "shift" / (std::string(c.name) + "-3.h5");
    score(split);
    std::map<std::string, double> dece;
    for (const auto& m : methods) {
      const auto r = RunCalib("evaluate --data " + Q(split) + " --part all --thresholds 0.1 --artefact " +
                              Q(dir / (m + ".json")) + " --json - --no-curves");
      REQUIRE(r.exit_status == 0);
      dece[m] = nlohmann::json::parse(r.output)["metrics"]["dece"].get<double>();
      mean[m] += dece[m] / static_cast<double>(Corruptions().size());
    }
    INFO(c.name << ": PS " << dece["PS"] << ", DA-PS " << dece["DA-PS"] << ", IR " << dece["IR"] << ", DA-IR " << dece["DA-IR"]);
    ps_wins += dece["DA-PS"] < dece["PS"];
    ir_wins += dece["DA-IR"] < dece["IR"];
  }
  INFO("mean D-ECE: PS " << mean["PS"] << ", DA-PS " << mean["DA-PS"] << ", IR " << mean["IR"] << ", DA-IR " << mean["DA-IR"]);
  CHECK(mean["DA-PS"] <= mean["PS"] - 0.5);
  CHECK(mean["DA-IR"] <= mean["IR"] - 0.8);
  CHECK(ps_wins >= 7);
  CHECK(ir_wins >= 7);
}
