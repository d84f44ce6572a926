#include "calib/golden_vectors.hpp"

#include <algorithm>
#include <cmath>

#include "calib/rng.hpp"
#include "calib/z_source.hpp"

namespace calib {
namespace {

// Logits spanning the useful range, both signs, and zero.
constexpr double kProbeLogits[] = {-9.0, -4.5, -2.0, -1.0, -0.25, 0.0, 0.3, 1.0, 2.5, 5.0, 9.0};
// At most this many knots or edges of a map are probed per class.
constexpr size_t kMaxProbedKnots = 8;
// Pseudo-random probes per class on top of the fixed ones: arbitrary
// doubles, so that a build whose arithmetic differs from calib's in the last
// bit (e.g. contracted to FMA) shows up in GoldenMaxError().
constexpr int kRandomProbes = 24;
constexpr std::uint64_t kProbeSeed = 20261213;

double LogitOf(double p) { return std::log(p / (1.0 - p)); }

// The densities that probe a density-aware fit for class c (a single 0
// where the method ignores density).
std::vector<double> ProbeDensities(const Artefact& a, const ThresholdFit& f, int c) {
  if (!a.DensityAware()) return {0.0};
  if (!maps::TraitsOf(f.z_source).standardised || !f.density) return {-1.5, 0.0, 1.5};
  const DensityStats& s = f.density->StatsOf(c);
  std::vector<double> out;
  for (double k : {-1.5, 0.0, 1.5}) out.push_back(std::clamp(s.mu + k * s.sigma, 0.0, 1.0));
  return out;
}

// The interval random probes draw the density argument from.
std::pair<double, double> DensityRange(const Artefact& a, const ThresholdFit& f, int c) {
  if (!a.DensityAware()) return {0.0, 0.0};
  if (!maps::TraitsOf(f.z_source).standardised || !f.density) return {-3.0, 3.0};
  const DensityStats& s = f.density->StatsOf(c);
  return {std::clamp(s.mu - 3.0 * s.sigma, 0.0, 1.0), std::clamp(s.mu + 3.0 * s.sigma, 0.0, 1.0)};
}

// Confidences p at which the class's map changes slope or value: the knots
// of isotonic maps and the edges of histograms, mapped back from the method's
// feature to p (at z = 0), with the midpoints to the next one.
std::vector<double> KnotConfidences(const ClassificationCalibrator& c) {
  std::vector<double> knots;
  maps::VisitMap(c.method, [&](auto tag) {
    using Map = typename decltype(tag)::type;
    if constexpr (Map::kTraits.kind != maps::FitKind::kSmooth) {
      const maps::TableView table = c.Table();
      for (size_t k = 0; k < table.x_size; ++k) {
        const double p = Map::ProbabilityOfFeature(c.params.data(), table.x[k]);
        if (std::isnan(p)) return;
        knots.push_back(p);
      }
    }
  });
  std::vector<double> out;
  if (knots.empty()) return out;
  const size_t step = std::max<size_t>(1, (knots.size() + kMaxProbedKnots - 1) / kMaxProbedKnots);
  for (size_t k = 0; k < knots.size(); k += step) {
    out.push_back(knots[k]);
    if (k + 1 < knots.size()) out.push_back(0.5 * (knots[k] + knots[k + 1]));
  }
  std::vector<double> inside;
  for (double p : out)
    if (p > 1e-12 && p < 1.0 - 1e-12) inside.push_back(p);
  return inside;
}

}  // namespace

GoldenVectors MakeGoldenVectors(const Artefact& a, const ThresholdFit& f) {
  std::vector<int> label;
  std::vector<double> logit, density, ego;
  std::vector<std::array<double, kBoxDims>> var;
  const bool regression = a.task() == Task::kRegression;
  // sigma^2 of x, y, z, l, w, h and kappa of yaw at scale 1.
  constexpr std::array<double, kBoxDims> kBaseVariance = {0.04, 0.04, 0.01, 0.02, 0.01, 0.01, 10.0};
  for (int c = 0; c < static_cast<int>(a.class_names.size()); ++c) {
    const std::vector<double> densities = ProbeDensities(a, f, c);
    const auto [density_lo, density_hi] = DensityRange(a, f, c);
    Rng rng(kProbeSeed, static_cast<std::uint64_t>(c));
    if (regression) {
      for (int r = 0; r < kRandomProbes; ++r) {
        std::array<double, kBoxDims> v{};
        for (int k = 0; k < kBoxDims; ++k)
          v[static_cast<size_t>(k)] = kBaseVariance[static_cast<size_t>(k)] * std::exp(rng.Uniform(-2.0, 2.0));
        label.push_back(c);
        ego.push_back(rng.Uniform(1.0, 80.0));
        density.push_back(rng.Uniform(density_lo, density_hi));
        var.push_back(v);
      }
      for (double scale : {0.25, 1.0, 4.0}) {
        for (double d : {3.0, 25.0, 60.0}) {
          for (double q : densities) {
            std::array<double, kBoxDims> v{};
            for (int k = 0; k < kBoxDims; ++k) v[static_cast<size_t>(k)] = kBaseVariance[static_cast<size_t>(k)] * scale;
            label.push_back(c);
            ego.push_back(d);
            density.push_back(q);
            var.push_back(v);
          }
        }
      }
      continue;
    }
    const auto& cal = std::get<ClassificationCalibrator>(f.SetFor(a.scope, c));
    std::vector<double> logits(std::begin(kProbeLogits), std::end(kProbeLogits));
    for (double p : KnotConfidences(cal)) logits.push_back(LogitOf(p));
    for (double l : logits) {
      for (double q : densities) {
        label.push_back(c);
        logit.push_back(l);
        density.push_back(q);
      }
    }
    for (int r = 0; r < kRandomProbes; ++r) {
      label.push_back(c);
      logit.push_back(rng.Uniform(-8.0, 8.0));
      density.push_back(rng.Uniform(density_lo, density_hi));
    }
  }

  const auto n = static_cast<Eigen::Index>(label.size());
  GoldenVectors g;
  g.label = Eigen::Map<const Eigen::ArrayXi>(label.data(), n);
  g.density = Eigen::Map<const Eigen::ArrayXd>(density.data(), n);
  // The rows as a detections table, calibrated by the functions `calib apply` calls.
  Detections d;
  d.class_names = a.class_names;
  d.label = g.label;
  if (a.DensityAware()) {
    ZSourceDataset(d, f.z_source) = g.density;
    d.density_model = a.density_model;
  }
  std::vector<Eigen::Index> rows(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) rows[static_cast<size_t>(i)] = i;
  if (regression) {
    g.ego_dist = Eigen::Map<const Eigen::ArrayXd>(ego.data(), n);
    g.var.resize(n, kBoxDims);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int k = 0; k < kBoxDims; ++k) g.var(i, k) = var[static_cast<size_t>(i)][static_cast<size_t>(k)];
    d.logit = Eigen::ArrayXd::Zero(n);
    d.ego_dist = g.ego_dist;
    d.var = g.var;
    // The scalar definitions, as the runtime and the exported header compute
    // them: they reproduce these to the bit.
    g.variance = CalibratedVariances(a, f, d, rows, "golden vectors", MapPath::kScalar);
  } else {
    g.logit = Eigen::Map<const Eigen::ArrayXd>(logit.data(), n);
    d.logit = g.logit;
    g.confidence = CalibratedConfidences(a, f, d, rows, "golden vectors", MapPath::kScalar);
  }
  return g;
}

}  // namespace calib
