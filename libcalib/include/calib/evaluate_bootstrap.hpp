// The frame bootstrap of one `calib evaluate` (and calib.evaluate in
// Python): the detector and every artefact on the same resamples of the
// part's frames, then every figure's interval and the paired comparisons.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "calib/bootstrap.hpp"
#include "calib/bootstrap_intervals.hpp"
#include "calib/evaluate_artefact.hpp"

namespace calib {

class EvaluateBootstrap {
 public:
  // Resamples drawn as `options` says, of the frames of `rows`; one figure
  // set for each of `evaluations` (the detector first).
  EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                    const BootstrapOptions& options, size_t evaluations);
  // Given resamples (draws[r]: the frames resample r draws, indices into the
  // part's sample values ascending; Resamples::FromDraws's rules, errors
  // naming `what`), with the intervals of `rule` (its confidence and
  // interval; its replicates and seed are the draws').
  EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                    const std::vector<std::vector<std::int64_t>>& draws, const BootstrapOptions& rule,
                    const std::string& what, size_t evaluations);

  // What EvaluateOnGrid takes for evaluation k (0: the detector, evaluated
  // first).
  GridBootstrap For(size_t k);

  // Once every evaluation is done: each one's intervals, and the paired
  // comparisons (CompareArtefacts) of `artefacts` (evaluation k + 1 is
  // artefacts[k]).
  std::vector<EvaluationIntervals> Intervals(const std::vector<const Evaluation*>& points) const;
  std::vector<PairedComparison> Comparisons(const std::vector<const Artefact*>& artefacts,
                                            const std::vector<const Evaluation*>& points) const;

  int replicates() const { return resamples_.replicates(); }
  double confidence() const { return confidence_; }
  IntervalKind interval() const { return interval_; }
  std::optional<std::uint64_t> seed() const { return seed_; }  // none: given resamples
  std::int64_t frames() const { return frames_.size(); }
  const ReplicateFigures& Replicates(size_t k) const { return replicates_.at(k); }

 private:
  FrameIndex frames_;
  Resamples resamples_;
  double confidence_;
  IntervalKind interval_;
  std::optional<std::uint64_t> seed_;
  std::vector<ReplicateFigures> replicates_;
};

}  // namespace calib
