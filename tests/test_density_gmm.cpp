// gmm against scikit-learn 1.2 (tests/golden/density/gmm.json): the
// log-densities of GaussianMixture.score_samples with its fitted
// parameters, an EM fit from the same k-means labels, and k-means' Lloyd
// iterations from given centres.
#include <catch2/catch.hpp>

#include "calib/density/gaussian_mixture.hpp"
#include "calib/density/kmeans.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using calib::test::DensityFixture;
using calib::test::RelativelyClose;

namespace {

GaussianMixtureParameters FixtureParameters(const nlohmann::json& fit) {
  GaussianMixtureParameters p;
  p.weights = test::Vector(fit["weights"]);
  p.means = test::Matrix(fit["means"]);
  for (const auto& c : fit["covariances"]) p.covariances.push_back(test::Matrix(c));
  return p;
}

}  // namespace

TEST_CASE("gmm: score_samples of scikit-learn's parameters to 1e-9", "[density][gmm]") {
  const auto doc = DensityFixture("gmm.json");
  const GaussianMixtureDensity density(FixtureParameters(doc["fit"]), "test");
  const RowMatrixXd held = test::MatrixF(doc["held_out"]).cast<double>();
  Eigen::VectorXd log_q(held.rows());
  density.LogDensity(held.data(), held.rows(), log_q.data());
  for (Eigen::Index i = 0; i < held.rows(); ++i) {
    CHECK(RelativelyClose(log_q(i), doc["held_out_score_samples"][static_cast<size_t>(i)].get<double>(), 1e-9));
  }
}

TEST_CASE("gmm: EM from scikit-learn's k-means labels reaches its fit", "[density][gmm]") {
  const auto doc = DensityFixture("gmm.json");
  const RowMatrixXd x = test::MatrixF(doc["train"]).cast<double>();
  const RowMatrixXd held = test::MatrixF(doc["held_out"]).cast<double>();
  Eigen::VectorXi labels(x.rows());
  for (Eigen::Index i = 0; i < x.rows(); ++i) labels(i) = doc["kmeans_labels"][static_cast<size_t>(i)].get<int>();
  GaussianMixtureOptions options;
  options.components = 3;
  const GaussianMixtureFit fit = FitGaussianMixtureFromLabels(x, labels, options, "test");
  const auto& want = doc["fit"];
  CHECK(fit.iterations == want["n_iter"].get<int>());
  CHECK(fit.converged == want["converged"].get<bool>());
  CHECK(RelativelyClose(fit.lower_bound, want["lower_bound"].get<double>(), 1e-9));
  // The held-out mean log-likelihood within 0.01 nats (the bound);
  // from the same labels, EM is the same arithmetic, so it is far closer.
  const GaussianMixtureDensity density(fit.parameters, "test");
  Eigen::VectorXd log_q(held.rows());
  density.LogDensity(held.data(), held.rows(), log_q.data());
  const double mean = log_q.mean(), want_mean = want["held_out_mean_log_likelihood"].get<double>();
  CHECK(std::abs(mean - want_mean) < 0.01);
  CHECK(std::abs(mean - want_mean) < 1e-8);
  for (int k = 0; k < 3; ++k) {
    CHECK(RelativelyClose(fit.parameters.weights(k), want["weights"][k].get<double>(), 1e-9));
    for (int j = 0; j < 4; ++j) {
      CHECK(std::abs(fit.parameters.means(k, j) - want["means"][k][j].get<double>()) < 1e-9);
    }
  }
}

TEST_CASE("k-means: Lloyd from given centres as scikit-learn's KMeans(init=array)", "[density][gmm]") {
  const auto doc = DensityFixture("gmm.json");
  const RowMatrixXd x = test::MatrixF(doc["train"]).cast<double>();
  KMeansOptions options;
  options.clusters = 3;
  const KMeansResult r = Lloyd(x, test::Matrix(doc["lloyd"]["init"]), options);
  CHECK(r.iterations == doc["lloyd"]["n_iter"].get<int>());
  for (Eigen::Index i = 0; i < x.rows(); ++i) CHECK(r.labels(i) == doc["lloyd"]["labels"][static_cast<size_t>(i)].get<int>());
  const RowMatrixXd want = test::Matrix(doc["lloyd"]["centers"]);
  CHECK((r.centers - want).cwiseAbs().maxCoeff() < 1e-10);
}

TEST_CASE("k-means++ picks distinct, spread seeds and the seeded fit finds the clusters", "[density][gmm]") {
  // Three tight clusters far apart: every seeding of k-means++ puts one seed
  // in each (a second seed in a taken cluster has a potential thousands of
  // times larger than one in the empty cluster), so the labels are the
  // clusters whatever the draws.
  RowMatrixXd x(90, 2);
  for (int i = 0; i < 90; ++i) {
    const double cx = (i % 3) * 100.0, jitter = 0.01 * (i / 3);
    x(i, 0) = cx + jitter;
    x(i, 1) = -cx + 0.5 * jitter;
  }
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    Rng rng(seed);
    KMeansOptions options;
    options.clusters = 3;
    const KMeansResult r = KMeans(x, options, rng);
    for (int i = 3; i < 90; ++i) CHECK(r.labels(i) == r.labels(i % 3));
    CHECK(r.labels(0) != r.labels(1));
    CHECK(r.labels(1) != r.labels(2));
    CHECK(r.labels(0) != r.labels(2));
  }
}

TEST_CASE("gmm: a fit by the model is seeded and has sklearn's defaults", "[density][gmm]") {
  const auto doc = DensityFixture("gmm.json");
  const RowMatrixXf x = test::MatrixF(doc["train"]);
  const std::vector<int> labels(static_cast<size_t>(x.rows()), 0);
  // Seed 4 draws a k-means++ seeding that merges two clusters (0.6 % of
  // seeds do, calib's and scikit-learn's alike: 13 and 11 of 2000): with
  // n_init 5 the best of five runs is kept, as sklearn keeps it.
  const auto request = test::Request("gmm", {{"n_components", "3"}, {"n_init", "5"}}, 4);
  const DensityModel a = FitDensityModel(FeatureView(x), labels, request);
  const DensityModel b = FitDensityModel(FeatureView(x), labels, request);
  const density::ParameterSet pa = a.classes[0].density->Parameters(), pb = b.classes[0].density->Parameters();
  for (size_t k = 0; k < pa.arrays.size(); ++k) CHECK((pa.arrays[k].values == pb.arrays[k].values).all());
  // sklearn's fit of this data (its own k-means draws) reaches a held-out
  // mean log-likelihood calib's seeded fit matches within 0.01 nats, and the
  // same training lower bound.
  const RowMatrixXf held = test::MatrixF(doc["held_out"]);
  Eigen::VectorXd log_q = ClassLogDensities(a, FeatureView(held)).col(0);
  CHECK(std::abs(log_q.mean() - doc["fit"]["held_out_mean_log_likelihood"].get<double>()) < 0.01);
  REQUIRE(a.classes[0].notes.size() == 3);
  CHECK(a.classes[0].notes[2].name == "lower_bound");
  CHECK(std::abs(a.classes[0].notes[2].value - doc["fit"]["lower_bound"].get<double>()) < 0.01);
  CHECK(a.settings.Real("reg_covar") == 1e-6);
  CHECK(a.settings.Real("tol") == 1e-3);
  CHECK(a.settings.Integer("max_iter") == 100);
  CHECK(test::Request("gmm").settings.Integer("n_init") == 1);
}
