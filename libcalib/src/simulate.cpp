#include "calib/simulate.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/rng.hpp"

namespace calib {
namespace {

constexpr int kNumClasses = 10;

// Per-class constants of the simulated detector.
struct ClassModel {
  double frequency;   // share of candidates
  double evidence;    // mean latent evidence (difficulty)
  double scale;       // logit = scale * evidence + bias: overconfidence
  double bias;
  double length, width, height;  // typical box size, metres
};

// car, truck, construction_vehicle, bus, trailer, barrier, motorcycle,
// bicycle, pedestrian, traffic_cone.
constexpr std::array<ClassModel, kNumClasses> kClasses = {{
    {0.30, 0.6, 1.6, 0.5, 4.6, 1.9, 1.7},
    {0.08, -0.2, 1.4, 0.3, 6.5, 2.5, 2.8},
    {0.02, -1.0, 1.2, -0.3, 6.0, 2.8, 3.0},
    {0.03, 0.2, 1.5, 0.4, 11.0, 2.9, 3.5},
    {0.03, -0.8, 1.3, 0.1, 12.0, 2.9, 3.8},
    {0.12, 0.3, 1.8, 0.6, 0.5, 2.5, 1.0},
    {0.03, -0.3, 1.4, 0.2, 2.1, 0.8, 1.5},
    {0.02, -0.6, 1.3, -0.4, 1.7, 0.6, 1.3},
    {0.25, 0.3, 1.7, 0.4, 0.7, 0.7, 1.75},
    {0.12, 0.0, 1.9, 0.8, 0.4, 0.4, 1.0},
}};

constexpr double kDensityMean = 0.7;    // typical in-distribution density
constexpr double kDensityScale = 0.15;  // its spread, for the effect sizes below
constexpr double kDensityEffect = 0.35; // logit gain of a +1 density deviation
constexpr double kMaxMatchDist = 2.0;   // nuScenes centre-distance matching

// Factor by which the detector misjudges the spread of output k for class c:
// below 1 overconfident, above 1 underconfident; both occur.
double VarianceMisjudgement(int c, int k) {
  return std::exp(0.45 * std::sin(1.7 * c + 2.3 * k + 0.5));
}

int DrawClass(Rng& rng) {
  double u = rng.Uniform(), cdf = 0.0;
  for (int c = 0; c < kNumClasses; ++c) {
    cdf += kClasses[c].frequency;
    if (u < cdf) return c;
  }
  return kNumClasses - 1;
}

}  // namespace

const std::vector<std::string>& NuScenesClassNames() {
  static const std::vector<std::string> names = {
      "car",        "truck",   "construction_vehicle", "bus",        "trailer",
      "barrier",    "motorcycle", "bicycle",           "pedestrian", "traffic_cone"};
  return names;
}

const std::vector<CorruptionProfile>& Corruptions() {
  static const std::vector<CorruptionProfile> profiles = {
      {"snow", 0.30, 0.50, 0.30},          {"fog", 0.25, 0.40, 0.20},
      {"motionblur", 0.20, 0.60, 0.10},    {"brightness", 0.10, 0.20, 0.05},
      {"darkness", 0.28, 0.50, 0.25},      {"beamsreducing", 0.22, 0.45, 0.20},
      {"pointsreducing", 0.18, 0.35, 0.15}, {"spatialmisalignment", 0.15, 0.80, 0.10},
  };
  return profiles;
}

bool SimulationOptions::IsValid(std::string* error) const {
  if (samples < 1 || samples > 10'000'000) {
    *error = "samples must lie in [1, 10000000]";
    return false;
  }
  if (shift_samples < 1 || shift_samples > 10'000'000) {
    *error = "shift_samples must lie in [1, 10000000]";
    return false;
  }
  if (!(candidates_per_sample > 0.0 && candidates_per_sample <= 300.0)) {
    *error = "candidates_per_sample must lie in (0, 300]";
    return false;
  }
  return true;
}

namespace {

// A split on random stream `stream`.
Detections SimulateSplitOn(const SimulationOptions& options, int corruption, int severity,
                           std::uint64_t stream) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("simulation: " + why);
  const bool shifted = corruption >= 0;
  const int num_corruptions = static_cast<int>(Corruptions().size());
  if (shifted && (corruption >= num_corruptions || severity < 1 || severity > 3)) {
    ThrowUsage("simulation: corruption index or severity out of range");
  }
  const CorruptionProfile none{"", 0.0, 0.0, 0.0};
  const CorruptionProfile& profile = shifted ? Corruptions()[corruption] : none;
  const double strength = shifted ? severity / 3.0 : 0.0;
  const int frames = shifted ? options.shift_samples : options.samples;
  Rng rng(options.seed, stream);

  // Rows are appended to plain vectors, then moved into the arrays.
  std::vector<std::int64_t> sample;
  std::vector<int> label;
  std::vector<double> logit, center_dist, ego_dist, density;
  std::vector<std::uint8_t> matched;
  std::vector<std::array<double, kBoxDims>> mean, var, gt;
  const double nan = std::nan("");

  for (int f = 0; f < frames; ++f) {
    // Scene-level conditions (weather, lighting) move the whole frame.
    const double frame_density_shift = rng.Normal(0.0, 0.04);
    const int candidates = rng.Poisson(options.candidates_per_sample);
    for (int j = 0; j < candidates; ++j) {
      const int c = DrawClass(rng);
      const ClassModel& cm = kClasses[c];
      const double d = 1.0 + 59.0 * std::sqrt(rng.Uniform());
      const double theta = rng.Uniform(-math::kPi, math::kPi);

      // Latent evidence: what the detector sees. Its logit follows the
      // evidence with a class-dependent overconfident map, blind to shift.
      const double evidence = cm.evidence - 0.025 * d + rng.Normal(0.0, 1.6);
      const double l = cm.scale * evidence + cm.bias + rng.Normal(0.0, 0.3);
      if (math::Sigmoid(l) < 0.01) {
        // Not cached, but the draws below are skipped too; the stream stays
        // a deterministic function of the options.
        continue;
      }

      // Query density: high in distribution, lower far away and under shift.
      double q = rng.Beta(6.0, 2.5) * (1.0 - 0.15 * d / 60.0);
      q = q * (1.0 - profile.density_drop * strength) + frame_density_shift;
      q = std::clamp(q, 0.0, 1.0);
      const double density_dev = (q - kDensityMean) / kDensityScale;

      // Whether it is a true positive: the evidence, the density, and the
      // corruption's extra precision loss.
      const double match_logit =
          evidence + kDensityEffect * density_dev - profile.precision_drop * strength;
      const bool is_tp = rng.Uniform() < math::Sigmoid(match_logit);

      // Predicted box.
      std::array<double, kBoxDims> mu;
      mu[0] = d * std::cos(theta);
      mu[1] = d * std::sin(theta);
      mu[3] = cm.length * std::exp(rng.Normal(0.0, 0.1));
      mu[4] = cm.width * std::exp(rng.Normal(0.0, 0.1));
      mu[5] = cm.height * std::exp(rng.Normal(0.0, 0.1));
      mu[2] = -1.8 + 0.5 * mu[5] + rng.Normal(0.0, 0.1);
      mu[6] = rng.Uniform(-math::kPi, math::kPi);

      // True residual spread grows with distance, with low density, with the
      // corruption, and shrinks with evidence. The predicted spread grows
      // more slowly with distance and is misjudged per class and output.
      const std::array<double, kBoxDims> base = {0.25,         0.25,          0.15,
                                                 0.08 * mu[3], 0.08 * mu[4], 0.08 * mu[5],
                                                 0.15};
      const double true_factor = (1.0 + d / 25.0) * std::exp(-0.8 * (q - kDensityMean)) *
                                 (1.0 + profile.residual_growth * strength) *
                                 std::exp(-0.15 * std::clamp(evidence, -3.0, 3.0));
      std::array<double, kBoxDims> v, sd_true;
      for (int k = 0; k < kBoxDims; ++k) {
        sd_true[k] = base[k] * true_factor;
        const double sd_pred = base[k] * (1.0 + d / 40.0) * VarianceMisjudgement(c, k) *
                               std::exp(rng.Normal(0.0, 0.25));
        v[k] = k == kYawColumn ? 1.0 / (sd_pred * sd_pred) : sd_pred * sd_pred;
      }

      std::array<double, kBoxDims> g;
      double cd = nan;
      if (is_tp) {
        std::array<double, kBoxDims> res;
        for (int k = 0; k < kBoxDims; ++k) res[k] = rng.Normal(0.0, sd_true[k]);
        // A true positive lies within the matching distance: redraw the
        // ground-plane offset until it does (truncating the tails, as
        // matching does), with a bounded number of tries.
        for (int tries = 0; std::hypot(res[0], res[1]) > kMaxMatchDist; ++tries) {
          if (tries == 50) {
            const double shrink = 0.99 * kMaxMatchDist / std::hypot(res[0], res[1]);
            res[0] *= shrink;
            res[1] *= shrink;
            break;
          }
          res[0] = rng.Normal(0.0, sd_true[0]);
          res[1] = rng.Normal(0.0, sd_true[1]);
        }
        for (int k = 0; k < kBoxDims; ++k) g[k] = mu[k] + res[k];
        for (int k = 3; k < 6; ++k) g[k] = std::max(g[k], 0.05);
        g[6] = math::WrapAngle(g[6]);
        cd = std::hypot(res[0], res[1]);
      } else {
        g.fill(nan);
      }

      sample.push_back(f);
      label.push_back(c);
      logit.push_back(l);
      matched.push_back(is_tp ? 1 : 0);
      center_dist.push_back(cd);
      ego_dist.push_back(d);
      density.push_back(q);
      mean.push_back(mu);
      var.push_back(v);
      gt.push_back(g);
    }
  }

  Detections out;
  out.class_names = NuScenesClassNames();
  out.split = "val";
  if (shifted) {
    out.corruption = std::string(profile.name);
    out.severity = severity;
  }
  const auto n = static_cast<Eigen::Index>(logit.size());
  out.sample = Eigen::Map<const Int64Array>(sample.data(), n);
  out.label = Eigen::Map<const Eigen::ArrayXi>(label.data(), n);
  out.logit = Eigen::Map<const Eigen::ArrayXd>(logit.data(), n);
  out.matched = Eigen::Map<const ByteArray>(matched.data(), n);
  out.center_dist = Eigen::Map<const Eigen::ArrayXd>(center_dist.data(), n);
  out.ego_dist = Eigen::Map<const Eigen::ArrayXd>(ego_dist.data(), n);
  out.density = Eigen::Map<const Eigen::ArrayXd>(density.data(), n);
  auto to_box = [n](const std::vector<std::array<double, kBoxDims>>& rows) {
    BoxArray box(n, kBoxDims);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int k = 0; k < kBoxDims; ++k) box(i, k) = rows[static_cast<size_t>(i)][k];
    return box;
  };
  out.mean = to_box(mean);
  out.var = to_box(var);
  out.gt = to_box(gt);
  return out;
}

}  // namespace

Detections SimulateSplit(const SimulationOptions& options, int corruption, int severity) {
  const bool shifted = corruption >= 0;
  return SimulateSplitOn(options, corruption, severity,
                         shifted ? static_cast<std::uint64_t>(1 + 3 * corruption + (severity - 1)) : 0);
}

Detections SimulateTrainingSplit(const SimulationOptions& options) {
  // Stream 50: apart from the validation split (0) and the shifted ones (1..24).
  return SimulateSplitOn(options, -1, 0, 50);
}

}  // namespace calib
