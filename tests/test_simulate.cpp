// The simulated detector: deterministic, and showing the patterns the issue
// asks for (class imbalance, overconfidence, distance-dependent and
// miscalibrated variances, shifted splits where density and precision drop
// while the detector's own outputs do not follow).
#include <catch2/catch.hpp>
#include <cmath>
#include <map>

#include "calib/math.hpp"
#include "calib/simulate.hpp"

using namespace calib;

namespace {

SimulationOptions Small() {
  SimulationOptions o;
  o.seed = 3;
  o.samples = 600;
  o.shift_samples = 600;
  return o;
}

double Mean(const Eigen::ArrayXd& a) { return a.mean(); }

struct SplitStats {
  double density = 0, precision = 0, score = 0, pred_sd_x = 0, resid_sd_x = 0;
};

SplitStats Stats(const Detections& d) {
  SplitStats s;
  double above = 0, tp = 0, n_tp = 0, r2 = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double p = math::Sigmoid(d.logit(i));
    s.score += p;
    s.pred_sd_x += std::sqrt((*d.var)(i, 0));
    if (p >= 0.05) {
      ++above;
      tp += d.matched(i);
    }
    if (d.matched(i)) {
      ++n_tp;
      const double r = (*d.gt)(i, 0) - (*d.mean)(i, 0);
      r2 += r * r;
    }
  }
  s.density = Mean(*d.density);
  s.precision = tp / above;
  s.score /= d.size();
  s.pred_sd_x /= d.size();
  s.resid_sd_x = std::sqrt(r2 / n_tp);
  return s;
}

}  // namespace

TEST_CASE("simulation is a function of the seed", "[simulate]") {
  const Detections a = SimulateSplit(Small(), -1, 0);
  const Detections b = SimulateSplit(Small(), -1, 0);
  SimulationOptions other = Small();
  other.seed = 4;
  const Detections c = SimulateSplit(other, -1, 0);
  REQUIRE(a.size() == b.size());
  CHECK((a.logit == b.logit).all());
  CHECK(((*a.gt == *b.gt) || (a.gt->isNaN() && b.gt->isNaN())).all());
  CHECK((a.size() != c.size() || (a.logit != c.logit).any()));
}

TEST_CASE("simulated validation split looks like nuScenes val", "[simulate]") {
  const Detections d = SimulateSplit(Small(), -1, 0);
  // Tens of detections per frame above 0.05.
  double above = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i) above += math::Sigmoid(d.logit(i)) >= 0.05;
  CHECK(above / 600 > 20);
  CHECK(above / 600 < 80);
  // Imbalance: cars and pedestrians common, construction vehicles and bicycles rare.
  std::map<int, int> count;
  for (Eigen::Index i = 0; i < d.size(); ++i) ++count[d.label(i)];
  const auto& names = NuScenesClassNames();
  auto idx = [&](const char* n) { return int(std::find(names.begin(), names.end(), n) - names.begin()); };
  CHECK(count[idx("car")] > 8 * count[idx("construction_vehicle")]);
  CHECK(count[idx("pedestrian")] > 8 * count[idx("bicycle")]);
  // Matched rows carry finite ground truth within the matching distance.
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    if (d.matched(i)) {
      REQUIRE(d.center_dist(i) <= 2.0);
      REQUIRE(std::isfinite((*d.gt)(i, 6)));
    }
  }
}

TEST_CASE("simulated confidences are overconfident where they are high", "[simulate]") {
  const Detections d = SimulateSplit(Small(), -1, 0);
  double n = 0, tp = 0, score = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double p = math::Sigmoid(d.logit(i));
    if (p >= 0.7) {
      ++n;
      tp += d.matched(i);
      score += p;
    }
  }
  REQUIRE(n > 1000);
  CHECK(tp / n < score / n - 0.05);
}

TEST_CASE("simulated variances grow with distance and are misjudged both ways", "[simulate]") {
  const Detections d = SimulateSplit(Small(), -1, 0);
  double near_var = 0, far_var = 0, near_n = 0, far_n = 0;
  // Per class: ratio of predicted to true spread of x for true positives.
  std::vector<double> pred(10, 0), resid(10, 0), n(10, 0);
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double e = (*d.ego_dist)(i);
    if (e < 15) near_var += (*d.var)(i, 0), ++near_n;
    if (e > 45) far_var += (*d.var)(i, 0), ++far_n;
    if (d.matched(i)) {
      const int c = d.label(i);
      const double r = (*d.gt)(i, 0) - (*d.mean)(i, 0);
      resid[c] += r * r;
      pred[c] += (*d.var)(i, 0);
      ++n[c];
    }
  }
  CHECK(far_var / far_n > 2 * near_var / near_n);
  int over = 0, under = 0;
  for (int c = 0; c < 10; ++c) {
    if (n[c] < 30) continue;
    const double ratio = pred[c] / resid[c];
    over += ratio < 0.8;
    under += ratio > 1.25;
  }
  CHECK(over >= 1);
  CHECK(under >= 1);
}

TEST_CASE("shifted splits lose density and precision while outputs stay put", "[simulate]") {
  const SplitStats id = Stats(SimulateSplit(Small(), -1, 0));
  const SplitStats s1 = Stats(SimulateSplit(Small(), 0, 1));
  const SplitStats s3 = Stats(SimulateSplit(Small(), 0, 3));
  CHECK(s1.density < id.density);
  CHECK(s3.density < s1.density - 0.05);
  CHECK(s3.precision < id.precision - 0.05);
  CHECK(s3.resid_sd_x > 1.2 * id.resid_sd_x);
  // The detector does not follow: mean score and predicted spread within 3%.
  CHECK(std::abs(s3.score - id.score) < 0.03 * id.score);
  CHECK(std::abs(s3.pred_sd_x - id.pred_sd_x) < 0.03 * id.pred_sd_x);
  // Every corruption and severity is simulated and labelled.
  CHECK(Corruptions().size() == 8);
  const Detections fog2 = SimulateSplit(Small(), 1, 2);
  CHECK(fog2.corruption == "fog");
  CHECK(fog2.severity == 2);
}
