// Do the intervals cover? (issue 29, "Done when"): simulated frames whose
// true D-ECE is known from a very large sample; 95 % frame-bootstrap
// intervals from many small samples must cover it in 90-99 % of them.
//
// The detector: a frame holds 1 + Poisson(9) detections of one class with
// confidences s ~ U(0.3, 1); a detection is a true positive with
// probability sigmoid(logit(s - 0.2) + u_f), u_f ~ N(0, 0.6) shared by the
// frame's detections (frames differ in difficulty: detections of a frame are
// not independent, which is why frames are resampled). Overconfident by
// about 0.2 in every bin, so that D-ECE's small-sample bias (the |.| of a
// noisy bin) is small beside its spread: a percentile interval is then
// expected to cover near its nominal rate.
//
// Tolerances: 300 small samples of 300 frames (about 3000 detections) with
// 200 resamples each, 95 % intervals; the count of intervals covering must
// lie in [270, 297], the 90-99 % the issue fixes. It is Binomial(300, p):
// sd 4.1 at the p = 0.94 seen (282; 928 of 1000 samples of 150 frames: the
// percentile interval is a little narrow on small samples), so the band is
// about 3 sd either side; the seeds are fixed, so the test gives the same
// count every run. The basic intervals (--interval basic) of the same
// resamples too: 282 as well (the bias is small here by design). The true D-ECE: 200,000 frames (about 2 million
// detections), whose own sampling error (about 0.02 points of D-ECE) is a
// hundredth of an interval's half-width (about 2). About 0.5 s of CPU in a
// Release build.
#include <catch2/catch.hpp>
#include <cmath>

#include "calib/bootstrap.hpp"
#include "calib/bootstrap_intervals.hpp"
#include "calib/evaluate.hpp"
#include "calib/math.hpp"
#include "calib/resamples.hpp"
#include "calib/rng.hpp"

using namespace calib;

namespace {

struct Simulated {
  EvaluationInput input;
  Int64Array sample;
};

Simulated SimulateFrames(int frames, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> s;
  std::vector<std::uint8_t> y;
  std::vector<std::int64_t> sample;
  for (int f = 0; f < frames; ++f) {
    const double difficulty = rng.Normal(0.0, 0.6);
    const int n = 1 + rng.Poisson(9.0);
    for (int k = 0; k < n; ++k) {
      const double score = rng.Uniform(0.3, 1.0);
      const double p = score - 0.2;
      const double precision = math::Sigmoid(std::log(p / (1.0 - p)) + difficulty);
      s.push_back(score);
      y.push_back(rng.Uniform() < precision ? 1 : 0);
      sample.push_back(f);
    }
  }
  Simulated out;
  const auto n = static_cast<Eigen::Index>(s.size());
  out.input.num_classes = 1;
  out.input.label = Eigen::ArrayXi::Zero(n);
  out.input.selection_score = Eigen::Map<const Eigen::ArrayXd>(s.data(), n);
  out.input.matched = Eigen::Map<const ByteArray>(y.data(), n);
  out.input.center_dist = Eigen::ArrayXd::Zero(n);
  out.input.regression_absent_reason = "simulated: no boxes";
  out.sample = Eigen::Map<const Int64Array>(sample.data(), n);
  return out;
}

EvaluationOptions ClassificationOnly() {
  EvaluationOptions options;
  options.keep_curves = false;
  options.regression_metrics = false;
  return options;
}

std::vector<Eigen::Index> AllRows(Eigen::Index n) {
  std::vector<Eigen::Index> rows(static_cast<size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) rows[static_cast<size_t>(j)] = j;
  return rows;
}

}  // namespace

TEST_CASE("95 % intervals of D-ECE cover the true D-ECE in 90-99 % of small samples", "[bootstrap][coverage]") {
  const std::vector<double> grid = {0.0};
  const Simulated large = SimulateFrames(200000, 1);
  const double truth = *Evaluate(large.input, grid, ClassificationOnly()).metrics[int(Metric::kDece)];
  // Overconfident by about 0.2 of precision: D-ECE near 20 %.
  CHECK(truth > 15.0);
  CHECK(truth < 25.0);

  int covered = 0, covered_basic = 0;
  const int trials = 300;
  double width = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    const Simulated small = SimulateFrames(300, 1000 + static_cast<std::uint64_t>(trial));
    const auto rows = AllRows(small.input.selection_score.size());
    const FrameIndex frames = IndexFrames(small.sample, rows);
    const Resamples resamples = Resamples::Draw(frames.size(), 200, static_cast<std::uint64_t>(trial));
    const Evaluation point = Evaluate(small.input, grid, ClassificationOnly());
    const ReplicateFigures reps = BootstrapEvaluate(small.input, frames, resamples, grid, ClassificationOnly());
    const auto interval = IntervalsOf(point, reps, 0.95).headline[int(Metric::kDece)];
    const auto basic = IntervalsOf(point, reps, 0.95, IntervalKind::kBasic).headline[int(Metric::kDece)];
    REQUIRE(interval);
    REQUIRE(basic);
    covered += interval->lo <= truth && truth <= interval->hi;
    covered_basic += basic->lo <= truth && truth <= basic->hi;
    width += interval->hi - interval->lo;
  }
  INFO("true D-ECE " << truth << "; " << covered << " of " << trials << " intervals cover it (basic: "
                     << covered_basic << "); mean width " << width / trials);
  CHECK(covered >= 270);
  CHECK(covered <= 297);
  CHECK(covered_basic >= 270);
  CHECK(covered_basic <= 297);
}
