// Example consumer of an installed calib (see CMakeLists.txt).
//
// 1. Loads the artefact with calib::runtime at the deployed threshold.
// 2. Checks the compiled-in export (fitted_confidence.hpp) against its
//    golden vectors, and the runtime against the same vectors.
// 3. Simulates a validation split with libcalib, calibrates every detection
//    above the threshold with both, checks that they agree, and reports D-ECE
//    before and after, and the cost per detection.
// Exit status 0 when everything agrees to 1e-12, 1 otherwise.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "calib/metrics.hpp"
#include "calib/runtime.hpp"
#include "calib/simulate.hpp"
#include "calib/version.hpp"
#include "fitted_confidence.hpp"

int main(int argc, char** argv) {
  const char* artefact = argc > 1 ? argv[1] : CALIB_ARTEFACT;
  calib::runtime::LoadOptions options;
  options.threshold = CALIB_THRESHOLD;
  calib::runtime::ConfidenceCalibrator runtime;
  try {
    runtime = calib::runtime::ConfidenceCalibrator::FromFile(artefact, options);
  } catch (const calib::runtime::LoadError& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  std::printf("consumer: built against calib %.*s; %s %s at threshold %g from %s\n",
              static_cast<int>(calib::Version().size()), calib::Version().data(),
              runtime.method_name(), runtime.classwise() ? "classwise" : "global",
              runtime.threshold(), artefact);

  bool ok = true;
  // The export checks itself; the runtime is checked on the same vectors.
  const double header_error = fitted::GoldenMaxError();
  double runtime_error = 0.0;
  for (const auto& c : fitted::kGolden)
    runtime_error = std::max(runtime_error,
                             std::fabs(runtime.Calibrate(c.logit, c.label, c.density) - c.expected));
  std::printf("golden vectors: %zu; max |error| header %g, runtime %g\n",
              sizeof fitted::kGolden / sizeof fitted::kGolden[0], header_error, runtime_error);
  ok = ok && header_error <= 1e-12 && runtime_error <= 1e-12;

  // A simulated split (libcalib) standing in for a drive log.
  calib::SimulationOptions sim;
  sim.seed = 2024;
  sim.samples = 300;
  const calib::Detections d = calib::SimulateSplit(sim, -1, 0);
  if (d.class_names != runtime.class_names()) {
    std::fprintf(stderr, "consumer: the artefact's classes are not the simulator's nuScenes classes\n");
    return 1;
  }
  std::vector<double> logit, density, raw;
  std::vector<int> label;
  std::vector<std::uint8_t> matched;
  std::vector<double> center_dist;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double p = 1.0 / (1.0 + std::exp(-d.logit(i)));
    if (p < runtime.threshold()) continue;
    logit.push_back(d.logit(i));
    label.push_back(d.label(i));
    density.push_back(d.density ? (*d.density)(i) : 0.0);
    raw.push_back(p);
    matched.push_back(d.matched(i));
    center_dist.push_back(d.center_dist(i));
  }
  const size_t n = logit.size();
  std::vector<double> calibrated(n), from_header(n);
  // The median of 21 passes over the split, in nanoseconds per detection.
  std::vector<double> pass_ns;
  for (int pass = 0; pass < 21; ++pass) {
    const auto start = std::chrono::steady_clock::now();
    runtime.CalibrateBatch(n, logit.data(), label.data(), density.data(), calibrated.data());
    const auto stop = std::chrono::steady_clock::now();
    pass_ns.push_back(std::chrono::duration<double, std::nano>(stop - start).count() / static_cast<double>(n));
  }
  std::nth_element(pass_ns.begin(), pass_ns.begin() + 10, pass_ns.end());
  const double ns = pass_ns[10];
  double disagreement = 0.0;
  for (size_t i = 0; i < n; ++i) {
    from_header[i] = fitted::Calibrate(logit[i], label[i], density[i]);
    disagreement = std::max(disagreement, std::fabs(from_header[i] - calibrated[i]));
  }
  ok = ok && disagreement <= 1e-12;
  const calib::ClassificationOptions metrics;
  const double dece_raw = calib::ComputeClassificationMetrics(raw, matched, center_dist, metrics).dece;
  const double dece_cal = calib::ComputeClassificationMetrics(calibrated, matched, center_dist, metrics).dece;
  std::printf("simulated split: %zu detections above the threshold; header vs runtime max |diff| %g\n",
              n, disagreement);
  std::printf("D-ECE (all classes pooled): %.2f%% uncalibrated, %.2f%% calibrated; runtime %.1f ns per detection (median of 21 passes)\n",
              100.0 * dece_raw, 100.0 * dece_cal, ns);
  std::printf("consumer: %s\n", ok ? "ok" : "MISMATCH");
  return ok ? 0 : 1;
}
