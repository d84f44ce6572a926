#include "calib/evaluate_bootstrap.hpp"

#include "calib/error.hpp"

namespace calib {
namespace {

const BootstrapOptions& Checked(const BootstrapOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(ErrorCode::kUsage, "bootstrap: " + error);
  return options;
}

// Given resamples: the rule's confidence and interval, checked (its number
// of resamples is the draws', which FromDraws checks).
const BootstrapOptions& CheckedRule(const BootstrapOptions& rule) {
  BootstrapOptions checked = rule;
  checked.replicates = 1;
  Checked(checked);
  return rule;
}

}  // namespace

EvaluateBootstrap::EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                                     const BootstrapOptions& options, size_t evaluations)
    : frames_(IndexFrames(sample, rows)),
      resamples_(Resamples::Draw(frames_.size(), Checked(options).replicates, options.seed)),
      confidence_(options.confidence),
      interval_(options.interval),
      seed_(options.seed),
      replicates_(evaluations) {}

EvaluateBootstrap::EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                                     const std::vector<std::vector<std::int64_t>>& draws,
                                     const BootstrapOptions& rule, const std::string& what, size_t evaluations)
    : frames_(IndexFrames(sample, rows)),
      resamples_(Resamples::FromDraws(frames_.size(), draws, what)),
      confidence_(CheckedRule(rule).confidence),
      interval_(rule.interval),
      replicates_(evaluations) {}

GridBootstrap EvaluateBootstrap::For(size_t k) {
  if (k >= replicates_.size()) throw Error(ErrorCode::kOther, "EvaluateBootstrap: no such evaluation");
  return GridBootstrap{frames_, resamples_, k == 0 ? nullptr : &replicates_[0], &replicates_[k]};
}

std::vector<EvaluationIntervals> EvaluateBootstrap::Intervals(const std::vector<const Evaluation*>& points) const {
  if (points.size() != replicates_.size())
    throw Error(ErrorCode::kOther, "EvaluateBootstrap: one point evaluation an evaluation");
  std::vector<EvaluationIntervals> out;
  for (size_t k = 0; k < points.size(); ++k)
    out.push_back(IntervalsOf(*points[k], replicates_[k], confidence_, interval_));
  return out;
}

std::vector<PairedComparison> EvaluateBootstrap::Comparisons(const std::vector<const Artefact*>& artefacts,
                                                             const std::vector<const Evaluation*>& points) const {
  std::vector<const ReplicateFigures*> replicates;
  for (const ReplicateFigures& r : replicates_) replicates.push_back(&r);
  return CompareArtefacts(artefacts, points, replicates, confidence_, interval_);
}

}  // namespace calib
