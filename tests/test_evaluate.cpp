// The evaluation protocol on hand-made inputs: selection on the detector's
// score, class-wise averaging over present classes, threshold means.
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/evaluate.hpp"
#include "calib/math.hpp"
#include "calib/split.hpp"
#include "support.hpp"

using namespace calib;

namespace {

// Three classes; class 2 never detected. Logits chosen so that scores are
// 0.2, 0.4, 0.6 and 0.8 (rounded), confidence equal to the score.
EvaluationInput FourDetections() {
  EvaluationInput in;
  in.num_classes = 3;
  in.label.resize(4);
  in.label << 0, 0, 1, 1;
  in.selection_score.resize(4);
  in.selection_score << 0.2, 0.4, 0.6, 0.8;
  in.confidence = in.selection_score;
  in.matched.resize(4);
  in.matched << 0, 1, 1, 0;
  in.center_dist.resize(4);
  in.center_dist << NAN, 1.0, 0.0, NAN;
  in.regression_absent_reason = "no boxes";
  return in;
}

}  // namespace

TEST_CASE("class-wise average weighs present classes equally", "[evaluate]") {
  const EvaluationInput in = FourDetections();
  EvaluationOptions options;
  const ThresholdResult t = EvaluateThreshold(in, 0.1, options);
  // Class 0: bins 5 (0.2, y 0) and 10 (0.4, y 1): D-ECE = (0.2 + 0.6) / 2.
  // Class 1: bins 15 (0.6, y 1) and 20 (0.8, y 0): (0.4 + 0.8) / 2.
  REQUIRE(t.classes[0].metrics[int(Metric::kDece)]);
  CHECK(*t.classes[0].metrics[int(Metric::kDece)] == Approx(40.0));
  CHECK(*t.classes[1].metrics[int(Metric::kDece)] == Approx(60.0));
  CHECK_FALSE(t.classes[2].metrics[int(Metric::kDece)]);
  CHECK(*t.metrics[int(Metric::kDece)] == Approx(50.0));
  // No box data: regression figures absent everywhere.
  CHECK_FALSE(t.metrics[int(Metric::kMcaXyz)]);
  CHECK(t.n_detections == 4);
  CHECK(t.n_true_positives == 2);
}

TEST_CASE("thresholds select on the detector's score, not the measured confidence",
          "[evaluate]") {
  EvaluationInput in = FourDetections();
  // Calibrated confidences all 0.05: a threshold of 0.5 still keeps the two
  // rows whose own score is >= 0.5.
  in.confidence.setConstant(0.05);
  const ThresholdResult t = EvaluateThreshold(in, 0.5, EvaluationOptions{});
  CHECK(t.n_detections == 2);
  CHECK(t.classes[0].n_detections == 0);
  // Class 1 only: |0.05 - 0.5| in one bin.
  CHECK(*t.metrics[int(Metric::kDece)] == Approx(45.0));
  // A threshold equal to a score keeps it (>=).
  CHECK(EvaluateThreshold(in, 0.8, EvaluationOptions{}).n_detections == 1);
}

TEST_CASE("a threshold that leaves nothing is absent, and the mean skips it", "[evaluate]") {
  const EvaluationInput in = FourDetections();
  const Evaluation e = Evaluate(in, {0.1, 0.5, 0.95}, EvaluationOptions{});
  REQUIRE(e.per_threshold.size() == 3);
  CHECK_FALSE(e.per_threshold[2].metrics[int(Metric::kDece)]);
  // 50 at 0.1; at 0.5 only class 1 (0.6 y 1, 0.8 y 0): 60.
  CHECK(*e.metrics[int(Metric::kDece)] == Approx((50.0 + 60.0) / 2));
  // Class 0 appears only at 0.1: its mean is its value there.
  CHECK(*e.class_means[0][int(Metric::kDece)] == Approx(40.0));
  CHECK_FALSE(e.class_means[2][int(Metric::kDece)]);
}

TEST_CASE("regression metrics need a true positive of the class", "[evaluate]") {
  EvaluationInput in = FourDetections();
  in.regression_absent_reason.clear();
  in.mean = BoxArray::Zero(4, kBoxDims);
  in.var = BoxArray::Ones(4, kBoxDims);
  in.gt = BoxArray::Constant(4, kBoxDims, NAN);
  in.gt->row(1).setConstant(0.5);
  in.matched << 0, 1, 0, 0;  // class 1 has detections but no true positive
  const ThresholdResult t = EvaluateThreshold(in, 0.1, EvaluationOptions{});
  CHECK(t.classes[0].metrics[int(Metric::kMcaXyz)]);
  CHECK_FALSE(t.classes[1].metrics[int(Metric::kMcaXyz)]);
  CHECK(t.classes[1].metrics[int(Metric::kDece)]);
  // One residual of 0.5 in every output: covered from p >= 2 Phi(0.5) - 1 =
  // 0.3829, i.e. k >= 39; the class mean is the class-0 value.
  double expected = 0;
  for (int k = 0; k < 100; ++k) {
    auto d = [](int j) { return std::abs((j >= 39 ? 1.0 : 0.0) - j / 100.0); };
    expected += 0.005 * (d(k) + d(k + 1));
  }
  CHECK(*t.metrics[int(Metric::kMcaXyz)] == Approx(100 * expected));
  // KS of M^2 = 0.75 against chi2(3): max(F, 1 - F).
  const double f = math::ChiSquareCdf(0.75, 3);
  CHECK(*t.metrics[int(Metric::kKsXyz)] == Approx(100 * std::max(f, 1 - f)));
}

TEST_CASE("evaluation results do not depend on the thread count", "[evaluate]") {
  const EvaluationInput in = FourDetections();
  const auto a = Evaluate(in, {0.1, 0.3, 0.5, 0.7}, EvaluationOptions{});
  const auto b = Summarise({EvaluateThreshold(in, 0.1, {}), EvaluateThreshold(in, 0.3, {}),
                            EvaluateThreshold(in, 0.5, {}), EvaluateThreshold(in, 0.7, {})},
                           3);
  for (int m = 0; m < kNumMetrics; ++m) CHECK(a.metrics[m] == b.metrics[m]);
}

namespace {

void CheckSameMetrics(const ThresholdResult& a, const ThresholdResult& b) {
  CHECK(a.n_detections == b.n_detections);
  for (int m = 0; m < kNumMetrics; ++m) {
    INFO("metric " << kMetricNames[static_cast<size_t>(m)]);
    CHECK(a.metrics[m] == b.metrics[m]);  // the same bits, not approximately
  }
}

}  // namespace

TEST_CASE("float32 boxes give the bits of the same values in double", "[evaluate]") {
  // Every value below is a float32, so both storages hold the same numbers.
  Detections d = test::SmallDetections(30);
  for (auto* box : {&*d.mean, &*d.var, &*d.gt}) *box = box->cast<float>().cast<double>();
  d.center_dist = d.center_dist.cast<float>().cast<double>();
  const std::vector<Eigen::Index> every = SelectPart(d.sample, Part::kAll, 0.4);
  const EvaluationInput wide = MakeEvaluationInput(d, every);
  Detections single = d;
  single.f32.mean = d.mean->cast<float>();
  single.f32.var = d.var->cast<float>();
  single.f32.gt = d.gt->cast<float>();
  single.mean.reset();
  single.var.reset();
  single.gt.reset();
  // Taking the arrays of every row, and gathering a part, as evaluate does.
  const EvaluationInput taken = MakeEvaluationInput(Detections(single), every);
  CHECK_FALSE(taken.mean);
  REQUIRE(taken.f32.mean);
  const auto test_rows = SelectPart(d.sample, Part::kTest, 0.4);
  const EvaluationInput part_wide = MakeEvaluationInput(d, test_rows);
  const EvaluationInput part_taken = MakeEvaluationInput(std::move(single), test_rows);
  CHECK(single.class_names == d.class_names);  // the attributes stay
  for (double t : {0.05, 0.3, 0.6}) {
    CheckSameMetrics(EvaluateThreshold(wide, t, {}), EvaluateThreshold(taken, t, {}));
    CheckSameMetrics(EvaluateThreshold(part_wide, t, {}), EvaluateThreshold(part_taken, t, {}));
  }
  CHECK(EvaluateThreshold(wide, 0.05, {}).metrics[int(Metric::kMcaXyz)]);
}

TEST_CASE("overrides measure what a copy with them replaced measures", "[evaluate]") {
  const EvaluationInput in = MakeEvaluationInput(test::SmallDetections(24), SelectPart(
      test::SmallDetections(24).sample, Part::kAll, 0.4));
  Eigen::ArrayXd confidence = Eigen::ArrayXd::LinSpaced(in.selection_score.size(), 0.1, 0.9);
  BoxArray var = BoxArray::Constant(in.selection_score.size(), kBoxDims, 0.25);
  EvaluationInput copy = in;
  copy.confidence = confidence;
  copy.var = var;
  EvaluationOverrides overrides;
  overrides.confidence = &confidence;
  overrides.var = &var;
  CheckSameMetrics(EvaluateThreshold(copy, 0.1, {}), EvaluateThreshold(in, 0.1, {}, overrides));
  // An empty confidence means the detector's own score.
  EvaluationInput own = in;
  own.confidence = in.selection_score;
  CheckSameMetrics(EvaluateThreshold(own, 0.1, {}), EvaluateThreshold(in, 0.1, {}));
}

TEST_CASE("an input built beside artefacts keeps in the detections what their maps read",
          "[evaluate]") {
  const Detections d = test::SmallDetections(30);
  const auto rows = SelectPart(d.sample, Part::kTest, 0.4);
  const EvaluationInput copied = MakeEvaluationInput(d, rows);
  // Confidence maps read the logit, the label, the ego distance and the density.
  Detections for_confidence = d;
  const EvaluationInput beside_confidence = MakeEvaluationInput(for_confidence, rows, {true, false});
  CHECK(for_confidence.logit.size() == d.logit.size());
  CHECK((for_confidence.label == d.label).all());
  CHECK(for_confidence.ego_dist);
  CHECK(for_confidence.density);
  CHECK_FALSE(for_confidence.var);
  CHECK_FALSE(for_confidence.mean);
  CHECK(for_confidence.matched.size() == 0);
  // Variance maps read the variances from the input, which takes them.
  Detections for_variance = d;
  const EvaluationInput beside_variance = MakeEvaluationInput(for_variance, rows, {false, true});
  CHECK(for_variance.logit.size() == 0);
  CHECK((for_variance.label == d.label).all());
  CHECK_FALSE(for_variance.var);
  REQUIRE(beside_variance.var);
  REQUIRE(copied.var);
  CHECK((*beside_variance.var == *copied.var).all());
  // Unless the input's are var_calibrated: then the detections keep theirs.
  Detections with_calibrated = d;
  with_calibrated.var_calibrated = *d.var * 2.0;
  const EvaluationInput calibrated = MakeEvaluationInput(with_calibrated, rows, {false, true});
  REQUIRE(with_calibrated.var);
  CHECK((*with_calibrated.var == *d.var).all());
  REQUIRE(calibrated.var);
  CHECK((*calibrated.var == 2.0 * *copied.var).all());
  for (double t : {0.05, 0.3, 0.6}) {
    CheckSameMetrics(EvaluateThreshold(copied, t, {}), EvaluateThreshold(beside_confidence, t, {}));
    CheckSameMetrics(EvaluateThreshold(copied, t, {}), EvaluateThreshold(beside_variance, t, {}));
  }
}

TEST_CASE("the true positives' variances measure what the whole override does", "[evaluate]") {
  const Detections d = test::SmallDetections(24);
  const EvaluationInput in = MakeEvaluationInput(d, SelectPart(d.sample, Part::kAll, 0.4));
  const Eigen::Index n = in.selection_score.size();
  BoxArray var(n, kBoxDims);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int k = 0; k < kBoxDims; ++k) var(i, k) = 0.2 + 0.01 * static_cast<double>(i + k);
  for (double t : {0.1, 0.4}) {
    INFO("t " << t);
    std::vector<Eigen::Index> tps;
    for (Eigen::Index i = 0; i < n; ++i)
      if (in.selection_score(i) >= t && in.matched(i) != 0) tps.push_back(i);
    REQUIRE(tps.size() > 2);
    BoxArray tp_var(static_cast<Eigen::Index>(tps.size()), kBoxDims);
    for (size_t j = 0; j < tps.size(); ++j) tp_var.row(static_cast<Eigen::Index>(j)) = var.row(tps[j]);
    EvaluationOverrides whole, compact;
    whole.var = &var;
    compact.true_positive_var = &tp_var;
    const ThresholdResult from_compact = EvaluateThreshold(in, t, {}, compact);
    CheckSameMetrics(EvaluateThreshold(in, t, {}, whole), from_compact);
    // The override is read: the detector's own variances measure otherwise.
    CHECK(from_compact.metrics[int(Metric::kMcaXyz)] !=
          EvaluateThreshold(in, t, {}).metrics[int(Metric::kMcaXyz)]);
    const BoxArray short_var = tp_var.topRows(tp_var.rows() - 1);
    EvaluationOverrides wrong;
    wrong.true_positive_var = &short_var;
    CHECK_THROWS_WITH(EvaluateThreshold(in, t, {}, wrong),
                      Catch::Contains("true_positive_var has " + std::to_string(short_var.rows())));
  }
}
