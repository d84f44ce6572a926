#include "calib/evaluate_bootstrap.hpp"

#include "calib/error.hpp"

namespace calib {
namespace {

const BootstrapOptions& Checked(const BootstrapOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw Error(ErrorCode::kUsage, "bootstrap: " + error);
  return options;
}

BootstrapOptions WithConfidence(double confidence) {
  BootstrapOptions options;
  options.confidence = confidence;
  return options;
}

}  // namespace

EvaluateBootstrap::EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                                     const BootstrapOptions& options, size_t evaluations)
    : frames_(IndexFrames(sample, rows)),
      resamples_(Resamples::Draw(frames_.size(), Checked(options).replicates, options.seed)),
      confidence_(options.confidence),
      seed_(options.seed),
      replicates_(evaluations) {}

EvaluateBootstrap::EvaluateBootstrap(const Int64Array& sample, const std::vector<Eigen::Index>& rows,
                                     const std::vector<std::vector<std::int64_t>>& draws, double confidence,
                                     const std::string& what, size_t evaluations)
    : frames_(IndexFrames(sample, rows)),
      resamples_(Resamples::FromDraws(frames_.size(), draws, what)),
      confidence_(Checked(WithConfidence(confidence)).confidence),
      replicates_(evaluations) {}

GridBootstrap EvaluateBootstrap::For(size_t k) {
  if (k >= replicates_.size()) throw Error(ErrorCode::kOther, "EvaluateBootstrap: no such evaluation");
  return GridBootstrap{frames_, resamples_, k == 0 ? nullptr : &replicates_[0], &replicates_[k]};
}

std::vector<EvaluationIntervals> EvaluateBootstrap::Intervals(const std::vector<const Evaluation*>& points) const {
  if (points.size() != replicates_.size())
    throw Error(ErrorCode::kOther, "EvaluateBootstrap: one point evaluation an evaluation");
  std::vector<EvaluationIntervals> out;
  for (size_t k = 0; k < points.size(); ++k) out.push_back(IntervalsOf(*points[k], replicates_[k], confidence_));
  return out;
}

std::vector<PairedComparison> EvaluateBootstrap::Comparisons(const std::vector<const Artefact*>& artefacts,
                                                             const std::vector<const Evaluation*>& points) const {
  std::vector<const ReplicateFigures*> replicates;
  for (const ReplicateFigures& r : replicates_) replicates.push_back(&r);
  return CompareArtefacts(artefacts, points, replicates, confidence_);
}

}  // namespace calib
