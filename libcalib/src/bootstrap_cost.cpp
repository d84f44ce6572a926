#include "calib/bootstrap_cost.hpp"

namespace calib {
namespace {

// Seconds of CPU a row (the detector) or a row and threshold (an artefact's
// own family): the per-frame statistics' build, and each resample's sums.
struct BootstrapRates {
  double build;
  double per_resample;
};

// Measured by `benchmarks/bootstrap_cost_model.sh FILE 3` (calib evaluate
// --part all --no-curves, medians of 3 runs in turn without --bootstrap and
// with 50 and 500 resamples; the detector alone and with a TS artefact of
// each task, the detector's part taken off the artefact's), FILE the default
// validation split of `calib synth --no-shift` (246,908 detections, 6000
// frames, 12 thresholds), on the shared 2-core machine at load 11-13: the
// detector 0.34, 0.48, 0.67 s; with a classification artefact 0.40, 0.69,
// 1.02 s; with a regression one 0.50, 0.99, 1.47 s. In the units of
// ExpectedEvaluationSeconds (apps/commands/sweep.cpp): the same runs' 0.34 s
// without --bootstrap is about its 0.39 s for that evaluation.
constexpr BootstrapRates kDetector{4.8e-7, 1.7e-9};
constexpr BootstrapRates kClassification{4.5e-8, 1.05e-10};
constexpr BootstrapRates kRegression{1.07e-7, 2.2e-10};

}  // namespace

double ExpectedBootstrapSeconds(std::int64_t rows, std::size_t thresholds, int replicates,
                                std::optional<Task> task) {
  if (replicates <= 0 || rows <= 0) return 0.0;
  const BootstrapRates& rates = !task                            ? kDetector
                                : *task == Task::kClassification ? kClassification
                                                                 : kRegression;
  // The detector's statistics serve every threshold at once; an artefact's
  // are built and summed threshold by threshold.
  const double units = static_cast<double>(rows) * (task ? static_cast<double>(thresholds) : 1.0);
  return units * (rates.build + rates.per_resample * static_cast<double>(replicates));
}

}  // namespace calib
