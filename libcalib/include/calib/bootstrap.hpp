// The frame bootstrap of DESIGN section 14: every figure of an evaluation
// (the nine calibration metrics, per threshold and for the threshold mean,
// class-averaged as Evaluate averages them) on every resample of the
// frames. A resample's figures are sums of per-frame sufficient statistics
// weighted by how often it draws each frame (the cost of a replicate is a
// pass over those sums, not an evaluation); KS reads the weights off one
// sorted order of the true positives. Replicates are computed in blocks of
// resamples, each lane alone, so that a figure does not depend on the
// number of resamples, the threads or the blocks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/evaluate.hpp"
#include "calib/resamples.hpp"

namespace calib {

// How an interval is read off the resamples' values v of a figure x:
// kPercentile, the (1 - c) / 2 and (1 + c) / 2 quantiles of v (DESIGN
// section 14's); kBasic, those quantiles reflected about x, [2x - q_hi,
// 2x - q_lo] (the "basic" or reverse-percentile interval, which takes off
// the shift of the resamples' values from x, a figure's bias on small data).
enum class IntervalKind { kPercentile, kBasic };

struct BootstrapOptions {
  int replicates = 1000;
  double confidence = 0.95;
  IntervalKind interval = IntervalKind::kPercentile;
  std::uint64_t seed = 0;

  bool IsValid(std::string* error) const;
};

// Every figure of one evaluation on every resample; NaN where a resample
// leaves a figure undefined (no detection, or no true positive, of any class
// at a threshold; a headline no threshold defines).
class ReplicateFigures {
 public:
  ReplicateFigures() = default;
  ReplicateFigures(int replicates, size_t thresholds);

  int replicates() const { return replicates_; }
  size_t thresholds() const { return thresholds_; }
  double PerThreshold(int r, size_t t, int metric) const { return per_threshold_[Index(r, t, metric)]; }
  double& PerThreshold(int r, size_t t, int metric) { return per_threshold_[Index(r, t, metric)]; }
  double Headline(int r, int metric) const {
    return headline_[static_cast<size_t>(r) * kNumMetrics + static_cast<size_t>(metric)];
  }
  // Copies one family's per-threshold figures from `from` (the detector's,
  // for an artefact that leaves that family alone; same resamples, same
  // grid, else an internal Error).
  void TakeFamily(const ReplicateFigures& from, bool classification);
  // The headline of each resample: the mean over the thresholds where its
  // class average exists (Summarise's rule).
  void Summarise();

 private:
  size_t Index(int r, size_t t, int metric) const {
    return (static_cast<size_t>(r) * thresholds_ + t) * kNumMetrics + static_cast<size_t>(metric);
  }
  int replicates_ = 0;
  size_t thresholds_ = 0;
  std::vector<double> per_threshold_;
  std::vector<double> headline_;
};

// The figures of `input` as it is (its own confidences and variances) on
// every resample, at every threshold of `thresholds`, Summarise()d. The
// families `options` leaves out stay NaN.
ReplicateFigures BootstrapEvaluate(const EvaluationInput& input, const FrameIndex& frames,
                                   const Resamples& resamples, const std::vector<double>& thresholds,
                                   const EvaluationOptions& options);

// Threshold t of `thresholds`' figures on every resample, with an artefact's
// outputs in place of the input's (EvaluateThreshold's overrides), into
// `out` (per threshold; out->Summarise() once every threshold is in). Safe
// to call for distinct t at the same time.
void BootstrapThreshold(const EvaluationInput& input, const FrameIndex& frames, const Resamples& resamples,
                        const std::vector<double>& thresholds, size_t t, const EvaluationOptions& options,
                        const EvaluationOverrides& overrides, ReplicateFigures* out);

}  // namespace calib
