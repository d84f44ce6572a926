// The density model's rules (DESIGN section 13 and docs/density.md): the
// fallback of a small class to the pooled fit, and the refusals of bad
// input, each with the row and rule named.
#include <catch2/catch.hpp>
#include <tbb/task_arena.h>

#include "calib/density/gda.hpp"
#include "calib/error.hpp"
#include "density_fixtures.hpp"

using namespace calib;
using namespace calib::density;
using Catch::Matchers::Contains;

namespace {

// n queries of class c at c * 10 + noise, in 3 dimensions.
struct Data {
  RowMatrixXf x;
  std::vector<int> labels;
};

Data Clusters(const std::vector<int>& sizes, std::uint64_t seed = 1) {
  Rng rng(seed);
  Data d;
  int n = 0;
  for (int s : sizes) n += s;
  d.x.resize(n, 3);
  int row = 0;
  for (size_t c = 0; c < sizes.size(); ++c) {
    for (int i = 0; i < sizes[c]; ++i, ++row) {
      for (int j = 0; j < 3; ++j) d.x(row, j) = static_cast<float>(10.0 * static_cast<double>(c) + rng.Normal());
      d.labels.push_back(static_cast<int>(c));
    }
  }
  return d;
}

template <typename F>
void CheckError(F f, ErrorCode code, const std::vector<std::string>& parts) {
  try {
    f();
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(e.code() == code);
    for (const auto& p : parts) CHECK_THAT(std::string(e.what()), Contains(p));
  }
}

}  // namespace

TEST_CASE("a class with fewer queries than it needs uses the pooled fit and quantiles", "[density][model]") {
  const Data d = Clusters({120, 60, 8});
  const DensityModel m = FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda"));
  // min_class_samples 50 by default: class 2 (8 queries) falls back.
  CHECK_FALSE(m.classes[0].fallback);
  CHECK_FALSE(m.classes[1].fallback);
  REQUIRE(m.classes[2].fallback);
  REQUIRE(m.pooled);
  CHECK(m.classes[2].density == m.pooled);
  CHECK(m.classes[2].quantiles.lo == m.pooled_quantiles.lo);
  CHECK(m.classes[2].quantiles.hi == m.pooled_quantiles.hi);
  // The prior stays the class's share: 8 / 188.
  CHECK(m.classes[2].log_prior == Approx(std::log(8.0 / 188.0)).epsilon(1e-15));
  // The pooled fit is the ML Gaussian of all 188 queries.
  std::vector<Eigen::Index> all(188);
  for (Eigen::Index i = 0; i < 188; ++i) all[static_cast<size_t>(i)] = i;
  const MeanCovariance ml = MaximumLikelihoodGaussian(ClassRows{FeatureView(d.x), all});
  const density::ParameterSet pooled = m.pooled->Parameters();
  const NamedArray& mean = pooled.Get("means", {1, 3}, "test");
  for (int j = 0; j < 3; ++j) CHECK(mean.values(j) == Approx(ml.mean(j)).epsilon(1e-14));
  // With min_class_samples 5, class 2 has its own fit (8 > D + 1 = 4).
  const DensityModel own = FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda", {{"min_class_samples", "5"}}));
  CHECK_FALSE(own.classes[2].fallback);
  CHECK_FALSE(own.pooled);
  // gda needs more queries than features whatever min_class_samples says.
  const Data tiny = Clusters({100, 3});
  const DensityModel t = FitDensityModel(FeatureView(tiny.x), tiny.labels, test::Request("gda", {{"min_class_samples", "1"}}));
  CHECK(t.classes[1].fallback);
}

TEST_CASE("too few queries even for the pooled fit are refused", "[density][model]") {
  const Data d = Clusters({2, 1});  // 3 queries in 3 dimensions: gda needs 4
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda")); }, ErrorCode::kInvalidData,
             {"3 training queries in all", "fewer than the 4 gda needs"});
}

TEST_CASE("an empty class is refused, naming it", "[density][model]") {
  Data d = Clusters({60, 60, 60});
  for (int& l : d.labels) {
    if (l == 1) l = 2;
  }
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda")); },
             ErrorCode::kInvalidData, {"class 1 ('1')", "no training query"});
  auto named = test::Request("gda");
  named.class_names = {"car", "truck", "bus", "trailer"};
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, named); }, ErrorCode::kInvalidData,
             {"class 1 ('truck')"});
}

TEST_CASE("labels out of range and non-finite features are refused with the row", "[density][model]") {
  Data d = Clusters({60, 60});
  auto request = test::Request("gda");
  request.source = {"TRAIN.h5: dataset '/features/query'", "TRAIN.h5: dataset '/features/label'"};
  request.class_names = {"car", "truck"};
  d.labels[17] = 2;
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, request); }, ErrorCode::kInvalidData,
             {"/features/label', row 17", "label 2 is outside [0, 2)"});
  d.labels[17] = -1;
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, request); }, ErrorCode::kInvalidData,
             {"row 17", "label -1"});
  d.labels[17] = 0;
  d.x(33, 2) = std::numeric_limits<float>::quiet_NaN();
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, request); }, ErrorCode::kInvalidData,
             {"/features/query', row 33, column 2", "nan", "finite"});
  d.x(33, 2) = std::numeric_limits<float>::infinity();
  CheckError([&] { FitDensityModel(FeatureView(d.x), d.labels, request); }, ErrorCode::kInvalidData,
             {"row 33, column 2", "inf"});
}

TEST_CASE("scoring refuses another feature dimension, labels out of range and non-finite queries", "[density][model]") {
  const Data d = Clusters({60, 60});
  const DensityModel m = FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda"));
  const FeatureSource source{"DETS.h5: dataset '/detections/query'", "DETS.h5: dataset '/detections/label'"};
  RowMatrixXf wide(4, 5);
  wide.setZero();
  const std::vector<int> labels = {0, 1, 0, 1};
  CheckError([&] { NormalizedDensity(m, FeatureView(wide), labels, source); }, ErrorCode::kInvalidData,
             {"/detections/query", "5 features", "fitted on 3"});
  RowMatrixXf q = d.x.topRows(4);
  const std::vector<int> bad = {0, 1, 2, 0};
  CheckError([&] { NormalizedDensity(m, FeatureView(q), bad, source); }, ErrorCode::kInvalidData,
             {"/detections/label', row 2", "outside [0, 2)"});
  q(3, 0) = -std::numeric_limits<float>::infinity();
  CheckError([&] { NormalizedDensity(m, FeatureView(q), labels, source); }, ErrorCode::kInvalidData,
             {"row 3, column 0", "-inf"});
}

TEST_CASE("gda: the same bits at 1 and 2 threads; joint jitter as DDU's code", "[density][model][gda]") {
  Data d = Clusters({200, 150, 90});
  // Class 1's third feature is constant: its covariance needs a jitter.
  for (Eigen::Index i = 0; i < d.x.rows(); ++i) {
    if (d.labels[static_cast<size_t>(i)] == 1) d.x(i, 2) = 4.0f;
  }
  auto fit_with = [&](int threads, const std::string& scope) {
    tbb::task_arena arena(threads);
    DensityModel m;
    arena.execute([&] { m = FitDensityModel(FeatureView(d.x), d.labels, test::Request("gda", {{"jitter_scope", scope}})); });
    return m;
  };
  const DensityModel one = fit_with(1, "class"), two = fit_with(2, "class");
  for (int c = 0; c < 3; ++c) {
    const auto a = one.classes[static_cast<size_t>(c)].density->Parameters();
    const auto b = two.classes[static_cast<size_t>(c)].density->Parameters();
    for (size_t k = 0; k < a.arrays.size(); ++k) CHECK((a.arrays[k].values == b.arrays[k].values).all());
  }
  CHECK(one.classes[0].notes[0].value == 0.0);
  CHECK(one.classes[1].notes[0].value == std::numeric_limits<double>::min());
  const DensityModel joint = fit_with(2, "joint");
  for (int c = 0; c < 3; ++c) CHECK(joint.classes[static_cast<size_t>(c)].notes[0].value == std::numeric_limits<double>::min());
}

TEST_CASE("gmm: the same seed gives the same bits at 1 and 2 threads", "[density][model][gmm]") {
  // Enough rows for several E-step blocks (512 rows each) per class.
  const Data d = Clusters({1500, 1100});
  const auto request = test::Request("gmm", {{"n_components", "3"}, {"n_init", "2"}}, 21);
  auto fit_with = [&](int threads) {
    tbb::task_arena arena(threads);
    DensityModel m;
    arena.execute([&] { m = FitDensityModel(FeatureView(d.x), d.labels, request); });
    return m;
  };
  const DensityModel one = fit_with(1), two = fit_with(2);
  for (int c = 0; c < 2; ++c) {
    const auto a = one.classes[static_cast<size_t>(c)].density->Parameters();
    const auto b = two.classes[static_cast<size_t>(c)].density->Parameters();
    for (size_t k = 0; k < a.arrays.size(); ++k) CHECK((a.arrays[k].values == b.arrays[k].values).all());
    CHECK(one.classes[static_cast<size_t>(c)].notes[2].value == two.classes[static_cast<size_t>(c)].notes[2].value);
  }
}
