#include "calib/simulate_raw.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/nuscenes_benchmark.hpp"
#include "calib/rng.hpp"

namespace calib {
namespace {

constexpr int kClasses = 10;

// Per class, in NuScenesClassNames' order: share of objects, typical size
// (l, w, h), whether it moves, the detector's logit offset (difficulty).
struct RawClassModel {
  double frequency;
  double length, width, height;
  bool moving;
  double difficulty;
};
constexpr std::array<RawClassModel, kClasses> kModels = {{
    {0.32, 4.6, 1.9, 1.7, true, 0.6},    // car
    {0.07, 6.5, 2.5, 2.8, true, 0.0},    // truck
    {0.02, 6.0, 2.8, 3.0, true, -0.8},   // construction_vehicle
    {0.02, 11.0, 2.9, 3.5, true, 0.3},   // bus
    {0.03, 12.0, 2.9, 3.8, true, -0.6},  // trailer
    {0.12, 0.5, 2.5, 1.0, false, 0.2},   // barrier
    {0.03, 2.1, 0.8, 1.5, true, -0.2},   // motorcycle
    {0.03, 1.7, 0.6, 1.3, true, -0.5},   // bicycle
    {0.24, 0.7, 0.7, 1.75, true, 0.2},   // pedestrian
    {0.12, 0.4, 0.4, 1.0, false, 0.4},   // traffic_cone
}};
// Attribute indices (nuscenes::AttributeNames()) each class draws from.
std::vector<int> Attributes(int c) {
  if (c == 8) return {0, 1, 2};
  if (c == 6 || c == 7) return {3, 4};
  if (c == 5 || c == 9) return {};
  return {5, 6, 7};
}

int DrawClass(Rng& rng) {
  double u = rng.Uniform(), cdf = 0;
  for (int c = 0; c < kClasses; ++c) {
    cdf += kModels[static_cast<size_t>(c)].frequency;
    if (u < cdf) return c;
  }
  return kClasses - 1;
}

struct Row {
  std::int64_t sample;
  int label, attribute;
  std::array<double, kBoxDims> box;
  std::array<double, 2> velocity, ego;
  double logit = 0;
  std::array<double, kBoxDims> var{};
  double density = 0;
  int num_pts = -1;
};

struct Split {
  double strength = 0;  // severity / 3
  double density_drop = 0, residual_growth = 0, precision_drop = 0;
};

Row ObjectAt(Rng& rng, std::int64_t frame, const std::array<double, 2>& pose) {
  Row g;
  g.sample = frame;
  g.label = DrawClass(rng);
  const RawClassModel& m = kModels[static_cast<size_t>(g.label)];
  // Ranges to 60 m: beyond the class range for some of every class.
  const double r = 1.0 + 59.0 * std::sqrt(rng.Uniform());
  const double theta = rng.Uniform(-math::kPi, math::kPi);
  g.ego = {r * std::cos(theta), r * std::sin(theta)};
  g.box = {pose[0] + g.ego[0], pose[1] + g.ego[1], rng.Normal(0.9, 0.3),
           m.length * std::exp(rng.Normal(0, 0.1)), m.width * std::exp(rng.Normal(0, 0.1)),
           m.height * std::exp(rng.Normal(0, 0.1)), math::WrapAngle(rng.Uniform(-math::kPi, math::kPi))};
  const double speed = m.moving && rng.Uniform() < 0.5 ? rng.Uniform(0.5, 12.0) : 0.0;
  g.velocity = {speed * std::cos(g.box[6]), speed * std::sin(g.box[6])};
  if (rng.Uniform() < 0.05) g.velocity = {std::nan(""), std::nan("")};
  const std::vector<int> attrs = Attributes(g.label);
  g.attribute = attrs.empty() || rng.Uniform() < 0.02 ? -1 : attrs[rng.UniformInt(attrs.size())];
  // Points fall with range; far small objects often have none.
  g.num_pts = rng.Poisson(std::min(400.0, 300.0 * std::exp(-r / 12.0) * m.height));
  return g;
}

// A prediction of object `g`: noisy box, class kept or confused, score from
// its quality.
Row Detect(Rng& rng, const Row& g, const Split& s, double score_shift) {
  Row p = g;
  const double r = std::hypot(g.ego[0], g.ego[1]);
  const double sd = (0.15 + 0.012 * r) * (1 + s.residual_growth * s.strength);
  const double dx = rng.Normal(0, sd), dy = rng.Normal(0, sd);
  p.box[0] += dx;
  p.box[1] += dy;
  p.ego = {g.ego[0] + dx, g.ego[1] + dy};
  p.box[2] += rng.Normal(0, 0.1);
  for (int k = 3; k < 6; ++k) p.box[static_cast<size_t>(k)] *= std::exp(rng.Normal(0, 0.08));
  p.box[6] = math::WrapAngle(g.box[6] + rng.Normal(0, 0.15) + (rng.Uniform() < 0.08 ? math::kPi : 0.0));
  const double vx = std::isnan(g.velocity[0]) ? 0.0 : g.velocity[0];
  const double vy = std::isnan(g.velocity[1]) ? 0.0 : g.velocity[1];
  p.velocity = {vx + rng.Normal(0, 0.8), vy + rng.Normal(0, 0.8)};
  if (rng.Uniform() < 0.06) p.label = DrawClass(rng);  // a wrong-class prediction of a real object
  const std::vector<int> attrs = Attributes(p.label);
  p.attribute = attrs.empty() ? -1 : (rng.Uniform() < 0.8 && g.attribute >= 0 && p.label == g.label
                                          ? g.attribute : attrs[rng.UniformInt(attrs.size())]);
  const double quality = -std::hypot(dx, dy) / 1.5;
  p.logit = 1.2 + kModels[static_cast<size_t>(p.label)].difficulty + 0.8 * quality - 0.02 * r -
            s.precision_drop * s.strength + score_shift + rng.Normal(0, 1.0);
  for (int k = 0; k < kBoxDims; ++k) {
    const double base = k < 2 ? sd : (k == 2 ? 0.1 : (k < 6 ? 0.08 * p.box[static_cast<size_t>(k)] : 0.15));
    const double predicted = base * std::exp(rng.Normal(0, 0.25));
    p.var[static_cast<size_t>(k)] = k == kYawColumn ? 1.0 / (predicted * predicted) : predicted * predicted;
  }
  p.density = std::clamp(rng.Beta(6.0, 2.5) * (1 - 0.15 * r / 60) * (1 - s.density_drop * s.strength), 0.0, 1.0);
  p.num_pts = -1;
  return p;
}

// A spurious prediction: anywhere to 65 m, low score.
Row Spurious(Rng& rng, std::int64_t frame, const std::array<double, 2>& pose, const Split& s) {
  Row p = ObjectAt(rng, frame, pose);
  p.logit = -1.8 + rng.Normal(0, 1.2) + 0.5 * s.precision_drop * s.strength;
  for (int k = 0; k < kBoxDims; ++k) p.var[static_cast<size_t>(k)] = k == kYawColumn ? 20.0 : 0.5;
  p.density = std::clamp(rng.Beta(3.0, 3.0) * (1 - s.density_drop * s.strength), 0.0, 1.0);
  p.num_pts = -1;
  return p;
}

template <typename Set>
void Fill(Set& b, const std::vector<Row>& rows) {
  const auto n = static_cast<Eigen::Index>(rows.size());
  b.sample.resize(n);
  b.label.resize(n);
  b.attribute.resize(n);
  b.box.resize(n, kBoxDims);
  b.velocity.resize(n, 2);
  b.ego_offset.resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row& r = rows[static_cast<size_t>(i)];
    b.sample(i) = r.sample;
    b.label(i) = r.label;
    b.attribute(i) = r.attribute;
    for (int k = 0; k < kBoxDims; ++k) b.box(i, k) = r.box[static_cast<size_t>(k)];
    for (int k = 0; k < 2; ++k) {
      b.velocity(i, k) = r.velocity[static_cast<size_t>(k)];
      b.ego_offset(i, k) = r.ego[static_cast<size_t>(k)];
    }
  }
}

}  // namespace

RawDetections SimulateRawSplit(const SimulationOptions& options, int corruption, int severity) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("simulation: " + why);
  const bool shifted = corruption >= 0;
  if (shifted && (corruption >= static_cast<int>(Corruptions().size()) || severity < 1 || severity > 3)) {
    ThrowUsage("simulation: corruption index or severity out of range");
  }
  Split s;
  std::string prefix = "val";
  if (shifted) {
    const CorruptionProfile& c = Corruptions()[static_cast<size_t>(corruption)];
    s = {severity / 3.0, c.density_drop, c.residual_growth, c.precision_drop};
    prefix = std::string(c.name) + "-" + std::to_string(severity);
  }
  const int frames = shifted ? options.shift_samples : options.samples;
  // Streams 100 + ...: apart from SimulateSplit's 0..24.
  Rng rng(options.seed, 100 + (shifted ? 1 + 3 * static_cast<std::uint64_t>(corruption) + static_cast<std::uint64_t>(severity - 1) : 0));
  RawDetections raw;
  raw.class_names = NuScenesClassNames();
  raw.attribute_names = nuscenes::AttributeNames();
  raw.split = "val";
  if (shifted) {
    raw.corruption = Corruptions()[static_cast<size_t>(corruption)].name;
    raw.severity = severity;
  }
  std::vector<Row> gt, pred;
  std::array<double, 2> pose = {rng.Uniform(-800, 800), rng.Uniform(-800, 800)};
  const double heading = rng.Uniform(-math::kPi, math::kPi);
  for (int f = 0; f < frames; ++f) {
    char token[64];
    std::snprintf(token, sizeof token, "%s-%06d", prefix.c_str(), f);
    raw.sample_tokens.emplace_back(token);
    // The ego vehicle drives on: a new pose every frame (a dyadic step, so
    // poses stay exact sums).
    pose[0] += 4.0 * std::cos(heading);
    pose[1] += 4.0 * std::sin(heading);
    std::vector<Row> frame_pred;
    const int objects = rng.Poisson(32.0);
    for (int j = 0; j < objects; ++j) {
      const Row g = ObjectAt(rng, f, pose);
      gt.push_back(g);
      const double r = std::hypot(g.ego[0], g.ego[1]);
      // Misses grow with range and with the corruption's severity.
      const double p_detect = math::Sigmoid(3.0 - 0.07 * r - 1.5 * s.precision_drop * s.strength * 3.0);
      if (rng.Uniform() >= p_detect) continue;
      frame_pred.push_back(Detect(rng, g, s, 0.0));
      if (rng.Uniform() < 0.07) frame_pred.push_back(Detect(rng, g, s, -1.0));  // a duplicate
    }
    const int spurious = rng.Poisson(10.0 * (1 + s.strength));
    for (int j = 0; j < spurious; ++j) frame_pred.push_back(Spurious(rng, f, pose, s));
    // The benchmark's limit of 500 per sample: the highest-scoring kept.
    if (frame_pred.size() > static_cast<size_t>(nuscenes::kMaxBoxesPerSample)) {
      std::stable_sort(frame_pred.begin(), frame_pred.end(), [](const Row& a, const Row& b) { return a.logit > b.logit; });
      frame_pred.resize(static_cast<size_t>(nuscenes::kMaxBoxesPerSample));
    }
    pred.insert(pred.end(), frame_pred.begin(), frame_pred.end());
  }
  Fill(raw.ground_truth, gt);
  raw.ground_truth.num_pts.resize(static_cast<Eigen::Index>(gt.size()));
  for (size_t i = 0; i < gt.size(); ++i) raw.ground_truth.num_pts(static_cast<Eigen::Index>(i)) = gt[i].num_pts;
  Predictions& p = raw.predictions;
  Fill(p, pred);
  const auto n = static_cast<Eigen::Index>(pred.size());
  p.logit = Eigen::ArrayXd(n);
  p.score.resize(n);
  p.var = BoxArray(n, kBoxDims);
  p.density = Eigen::ArrayXd(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row& r = pred[static_cast<size_t>(i)];
    (*p.logit)(i) = r.logit;
    p.score(i) = math::Sigmoid(r.logit);
    for (int k = 0; k < kBoxDims; ++k) (*p.var)(i, k) = r.var[static_cast<size_t>(k)];
    (*p.density)(i) = r.density;
  }
  return raw;
}

}  // namespace calib
