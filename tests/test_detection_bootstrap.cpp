// Detection quality on resamples of the frames (calib/detection_bootstrap.hpp):
// a resample's figures are the devkit's on its frames taken as distinct
// samples. Checked by hand on a small case, and against calib's own
// devkit-equivalent evaluation (EvaluateDetectionQuality, itself held to the
// devkit's figures by test_detection_golden.cpp) run on the explicit copies,
// bit for bit, on every devkit scenario, with its ties, and with scores
// rounded so that ties span frames and rows. The numpy side (the devkit
// itself on the copies) is python/tests/test_bootstrap_detection.py.
#include <tbb/global_control.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

#include "calib/detection_bootstrap.hpp"
#include "calib/matching.hpp"
#include "calib/nuscenes_benchmark.hpp"
#include "calib/rng.hpp"
#include "nuscenes_fixture.hpp"

namespace {

using calib::BoxSet;
using calib::DetectionQuality;

// A fixture's boxes as the devkit evaluates them (filtered), with their
// scores.
struct Boxes {
  BoxSet pred, gt;
  Eigen::ArrayXd score;
  std::vector<std::string> class_names;
};

Boxes FilteredBoxes(const calib::test::NuScenesFixture& f) {
  const std::vector<int> benchmark = calib::BenchmarkClassOfLabels(f.raw.class_names, "class_names");
  const auto pred_rows = calib::RowsEvaluated(f.raw.predictions, benchmark, f.class_range);
  const auto gt_rows = calib::RowsEvaluated(f.raw.ground_truth, benchmark, f.class_range, &f.raw.ground_truth.num_pts);
  Boxes b;
  b.pred = calib::TakeRows(static_cast<const BoxSet&>(f.raw.predictions), pred_rows);
  b.gt = calib::TakeRows(static_cast<const BoxSet&>(f.raw.ground_truth), gt_rows);
  b.score.resize(b.pred.size());
  for (Eigen::Index k = 0; k < b.pred.size(); ++k) b.score(k) = f.raw.predictions.score(pred_rows[static_cast<size_t>(k)]);
  b.class_names = f.raw.class_names;
  return b;
}

calib::FrameIndex FramesOf(const Boxes& b) {
  std::vector<Eigen::Index> rows(static_cast<size_t>(b.pred.size()));
  std::iota(rows.begin(), rows.end(), Eigen::Index{0});
  const std::vector<std::int64_t> truth(b.gt.sample.data(), b.gt.sample.data() + b.gt.size());
  return calib::IndexFrames(b.pred.sample, rows, truth);
}

// Appends row k of `from` to `to` (grown by one) with sample value `sample`.
void AppendRow(const BoxSet& from, Eigen::Index k, std::int64_t sample, BoxSet* to) {
  const Eigen::Index n = to->size();
  to->sample.conservativeResize(n + 1);
  to->label.conservativeResize(n + 1);
  to->box.conservativeResize(n + 1, Eigen::NoChange);
  to->velocity.conservativeResize(n + 1, Eigen::NoChange);
  to->attribute.conservativeResize(n + 1);
  to->ego_offset.conservativeResize(n + 1, Eigen::NoChange);
  to->sample(n) = sample;
  to->label(n) = from.label(k);
  to->box.row(n) = from.box.row(k);
  to->velocity.row(n) = from.velocity.row(k);
  to->attribute(n) = from.attribute(k);
  to->ego_offset.row(n) = from.ego_offset.row(k);
}

BoxSet EmptyLike(const BoxSet& b) {
  BoxSet out;
  out.box.resize(0, b.box.cols());
  out.velocity.resize(0, b.velocity.cols());
  out.ego_offset.resize(0, b.ego_offset.cols());
  return out;
}

// The resample written out: frame f becomes counts[f] samples with its
// predictions and ground truth, the copies one after the other where the
// frame stands in the devkit's list (samples in the order of their first
// prediction; frames with ground truth only after them).
Boxes Copies(const Boxes& b, const calib::FrameIndex& frames, const std::vector<std::int32_t>& counts) {
  std::vector<std::int32_t> order;  // frames in list order
  std::vector<bool> seen(static_cast<size_t>(frames.size()), false);
  for (Eigen::Index k = 0; k < b.pred.size(); ++k) {
    const std::int32_t f = frames.FrameOf(b.pred.sample(k));
    if (!seen[static_cast<size_t>(f)]) order.push_back(f), seen[static_cast<size_t>(f)] = true;
  }
  for (std::int32_t f = 0; f < frames.size(); ++f)
    if (!seen[static_cast<size_t>(f)]) order.push_back(f);
  Boxes out;
  out.pred = EmptyLike(b.pred);
  out.gt = EmptyLike(b.gt);
  out.class_names = b.class_names;
  std::vector<double> scores;
  std::int64_t next_sample = 0;
  for (const std::int32_t f : order) {
    for (std::int32_t copy = 0; copy < counts[static_cast<size_t>(f)]; ++copy, ++next_sample) {
      for (Eigen::Index k = 0; k < b.pred.size(); ++k) {
        if (frames.FrameOf(b.pred.sample(k)) != f) continue;
        AppendRow(b.pred, k, next_sample, &out.pred);
        scores.push_back(b.score(k));
      }
      for (Eigen::Index g = 0; g < b.gt.size(); ++g)
        if (frames.FrameOf(b.gt.sample(g)) == f) AppendRow(b.gt, g, next_sample, &out.gt);
    }
  }
  out.score = Eigen::Map<const Eigen::ArrayXd>(scores.data(), static_cast<Eigen::Index>(scores.size()));
  return out;
}

bool SameBits(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

void CheckSame(const DetectionQuality& got, const DetectionQuality& want) {
  const auto& classes = calib::nuscenes::DetectionClasses();
  for (size_t c = 0; c < classes.size(); ++c) {
    INFO(classes[c].name);
    for (size_t t = 0; t < calib::nuscenes::kDistances.size(); ++t) {
      INFO("AP at " << calib::nuscenes::kDistances[t] << ": " << got.label_aps[c][t] << " against "
                    << want.label_aps[c][t]);
      CHECK(SameBits(got.label_aps[c][t], want.label_aps[c][t]));
    }
    for (size_t e = 0; e < calib::nuscenes::kTpErrorNames.size(); ++e) {
      INFO(calib::nuscenes::kTpErrorNames[e] << ": " << got.label_tp_errors[c][e] << " against "
                                             << want.label_tp_errors[c][e]);
      CHECK(SameBits(got.label_tp_errors[c][e], want.label_tp_errors[c][e]));
    }
  }
  CHECK(SameBits(got.mean_ap, want.mean_ap));
  CHECK(SameBits(got.nd_score, want.nd_score));
  CHECK(got.n_predictions == want.n_predictions);
  CHECK(got.n_ground_truth == want.n_ground_truth);
  CHECK(got.n_true_positives == want.n_true_positives);
}

// Random counts that sum to the number of frames (a resample), or any
// counts (0 to 4) where `any`.
std::vector<std::int32_t> RandomCounts(std::int64_t frames, std::uint64_t seed, bool any) {
  calib::Rng rng(seed, 0);
  std::vector<std::int32_t> counts(static_cast<size_t>(frames), 0);
  for (std::int64_t k = 0; k < frames; ++k) {
    if (any) counts[static_cast<size_t>(k)] = static_cast<std::int32_t>(rng.Below(5));
    else ++counts[rng.Below(static_cast<std::uint64_t>(frames))];
  }
  return counts;
}

void CheckAgainstCopies(const Boxes& b, std::uint64_t seed) {
  const calib::FrameIndex frames = FramesOf(b);
  const calib::DetectionBootstrap boot(b.pred, b.score, b.gt, b.class_names, frames);
  // All ones: the figures of the data as they are.
  const std::vector<std::int32_t> ones(static_cast<size_t>(frames.size()), 1);
  {
    INFO("every frame once");
    CheckSame(boot.Resampled(ones), calib::EvaluateDetectionQuality(b.pred, b.score, b.gt, b.class_names));
  }
  for (int k = 0; k < 4; ++k) {
    const std::vector<std::int32_t> counts = RandomCounts(frames.size(), seed + static_cast<std::uint64_t>(k), k >= 2);
    INFO("counts " << k);
    const Boxes copies = Copies(b, frames, counts);
    CheckSame(boot.Resampled(counts),
              calib::EvaluateDetectionQuality(copies.pred, copies.score, copies.gt, copies.class_names));
  }
}

// Cars (4 x 2 x 1.5 m, yaw 0, at rest, no attribute) at (x, 0) in frames
// `sample`, one a row.
BoxSet CarsAt(const std::vector<std::pair<std::int64_t, double>>& cars) {
  const auto n = static_cast<Eigen::Index>(cars.size());
  BoxSet b;
  b.sample.resize(n);
  b.label = Eigen::ArrayXi::Zero(n);
  b.box.resize(n, 7);
  b.velocity = calib::VelocityArray::Zero(n, 2);
  b.attribute = Eigen::ArrayXi::Constant(n, -1);
  b.ego_offset = calib::EgoOffsetArray::Zero(n, 2);
  for (Eigen::Index k = 0; k < n; ++k) {
    b.sample(k) = cars[static_cast<size_t>(k)].first;
    b.box.row(k) << cars[static_cast<size_t>(k)].second, 0, 0, 4, 2, 1.5, 0;
    b.ego_offset(k, 0) = cars[static_cast<size_t>(k)].second;
  }
  return b;
}

}  // namespace

TEST_CASE("a resample's detection quality by hand", "[detection_bootstrap]") {
  // Frame 0: one car and a true positive at 0.3 m, score 0.9. Frame 1: one
  // car, missed, and a false positive of score 0.95 far from it.
  Boxes b;
  b.class_names = {"car"};
  b.gt = CarsAt({{0, 10.0}, {1, 10.0}});
  b.pred = CarsAt({{0, 10.3}, {1, 30.0}});  // 0.3 m from frame 0's car; 20 m from frame 1's
  b.score = (Eigen::ArrayXd(2) << 0.9, 0.95).finished();
  const calib::FrameIndex frames = FramesOf(b);
  const calib::DetectionBootstrap boot(b.pred, b.score, b.gt, b.class_names, frames);
  // The car's AP is that of every distance (0.3 m is below each, 0.5 m the
  // least: the devkit matches below the distance, not at it), the mean
  // over the ten classes a tenth of it (the others have no ground truth).
  const auto ap = [&](std::vector<std::int32_t> counts) {
    const DetectionQuality q = boot.Resampled(counts);
    for (double a : q.label_aps[0]) CHECK(a == q.label_aps[0][0]);
    CHECK(q.mean_ap == Approx(q.label_aps[0][0] / 10).epsilon(1e-15));
    return q.label_aps[0][0];
  };
  // As it is: steps FP then TP, npos 2: recall 0 and 0.5, precision 0 and
  // 0.5, so precision = recall up to recall 0.5 and 0 beyond. AP = sum over
  // recall points i/100, i = 11..100, of max(p - 0.1, 0), / 90 / 0.9
  // = sum_{k=1}^{40} k/100 / 81 = 8.2 / 81.
  CHECK(ap({1, 1}) == Approx(8.2 / 81).epsilon(1e-14));
  // Frame 0 twice: two true positives of two cars, precision 1 to recall 1:
  // AP (1 - 0.1) / 0.9 = 1.
  CHECK(ap({2, 0}) == Approx(1.0).epsilon(1e-14));
  // Frame 1 twice: no true positive: AP 0.
  CHECK(ap({0, 2}) == 0.0);
  // Frame 0 once, frame 1 twice: FP, FP (the copies), TP; npos 3: recall 0,
  // 0, 1/3, precision 0, 0, 1/3: precision = recall up to 1/3 and 0 beyond.
  // AP = sum_{k=1}^{23} k/100 / 81 = 2.76 / 81.
  CHECK(ap({1, 2}) == Approx(2.76 / 81).epsilon(1e-14));
  // The translation error of the one match, 0.3 m, at every operating point;
  // NDS = (5 mAP + the five scores) / 10 with the car's errors the means
  // (the other classes' errors are 1: no prediction).
  const std::vector<std::int32_t> twice_once = {2, 1};
  const DetectionQuality q = boot.Resampled(twice_once);
  CHECK(q.label_tp_errors[0][0] == Approx(0.3).epsilon(1e-14));
  CHECK(q.n_predictions == 3);
  CHECK(q.n_ground_truth == 3);
  CHECK(q.n_true_positives == 2);
}

TEST_CASE("a resample's detection quality is the devkit's on the explicit copies, bit for bit", "[detection_bootstrap]") {
  std::uint64_t seed = 1;
  for (const std::string& name : calib::test::NuScenesScenarios()) {
    INFO("scenario " << name);
    CheckAgainstCopies(FilteredBoxes(calib::test::LoadNuScenesFixture(name)), seed);
    seed += 10;
  }
}

TEST_CASE("ties across frames and rows: copies of runs of equal scores", "[detection_bootstrap]") {
  // Scores rounded to one decimal: most predictions of a class tie with
  // others, of other frames and of their own frame (as histogram binning's
  // or isotonic maps' confidences do).
  Boxes b = FilteredBoxes(calib::test::LoadNuScenesFixture("random_large"));
  for (double& s : b.score) s = std::round(s * 10) / 10;
  CheckAgainstCopies(b, 99);
}

TEST_CASE("detection replicates: each resample's figures, the same bits at any thread count", "[detection_bootstrap]") {
  const Boxes b = FilteredBoxes(calib::test::LoadNuScenesFixture("random_medium"));
  const calib::FrameIndex frames = FramesOf(b);
  const calib::DetectionBootstrap boot(b.pred, b.score, b.gt, b.class_names, frames);
  const calib::Resamples resamples = calib::Resamples::Draw(frames.size(), 9, 7);
  const calib::DetectionReplicates many = boot.Replicate(resamples);
  calib::DetectionReplicates one;
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    one = boot.Replicate(resamples);
  }
  REQUIRE(many.mean_ap.size() == 9);
  CHECK(one.mean_ap == many.mean_ap);
  CHECK(one.nd_score == many.nd_score);
  for (int r = 0; r < 9; ++r) {
    std::vector<std::int32_t> counts(static_cast<size_t>(frames.size()));
    for (std::int64_t f = 0; f < frames.size(); ++f) counts[static_cast<size_t>(f)] = static_cast<std::int32_t>(resamples.Count(r, f));
    const DetectionQuality q = boot.Resampled(counts);
    CHECK(many.mean_ap[static_cast<size_t>(r)] == q.mean_ap);
    CHECK(many.nd_score[static_cast<size_t>(r)] == q.nd_score);
  }
  // Resamples differ: the figures vary.
  CHECK(*std::min_element(many.mean_ap.begin(), many.mean_ap.end()) <
        *std::max_element(many.mean_ap.begin(), many.mean_ap.end()));
}

TEST_CASE("a frame with ground truth and no prediction is a frame of the resamples", "[detection_bootstrap]") {
  // zero_scores_quaternions: sample z2 has one car and no prediction.
  const Boxes b = FilteredBoxes(calib::test::LoadNuScenesFixture("zero_scores_quaternions"));
  const calib::FrameIndex frames = FramesOf(b);
  std::set<std::int64_t> with_predictions(b.pred.sample.data(), b.pred.sample.data() + b.pred.size());
  CHECK(frames.size() == static_cast<std::int64_t>(with_predictions.size()) + 1);
  // Drawing it more often lowers the recall: more missed cars.
  const calib::DetectionBootstrap boot(b.pred, b.score, b.gt, b.class_names, frames);
  std::vector<std::int32_t> counts(static_cast<size_t>(frames.size()), 1);
  const double as_is = boot.Resampled(counts).mean_ap;
  for (std::int64_t f = 0; f < frames.size(); ++f)
    if (!with_predictions.count(frames.sample[static_cast<size_t>(f)])) counts[static_cast<size_t>(f)] = 3;
  CHECK(boot.Resampled(counts).mean_ap < as_is);
}
