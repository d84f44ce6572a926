// gda: one maximum-likelihood Gaussian per class with DDU's jitter.
#include <array>

#include "calib/density/gda.hpp"
#include "calib/error.hpp"
#include "estimator_definitions.hpp"

namespace calib::density {
namespace {

constexpr std::array<std::string_view, 2> kJitterScopes = {"class", "joint"};

const std::array<SettingSpec, 1> kGdaSettings = {{
    {"jitter_scope", SettingKind::kChoice, 0, 0, 0, false, kJitterScopes, "class",
     "class: each class takes the first jitter of DDU's schedule its covariance needs; joint: every "
     "class takes the first one all classes' covariances work with (DDU's own code)"},
}};

[[noreturn]] void ThrowNoJitter(const std::string& what) {
  throw Error(ErrorCode::kFitFailed,
              what + ": no jitter of DDU's schedule (up to 0.1) gives the covariance a Cholesky "
                     "factor; the features hold values too large or not finite for a Gaussian");
}

// More queries than features: with n <= D the ML covariance is singular and
// every training query sits at Mahalanobis distance n - 1 exactly, so the
// quantiles could not normalise.
Eigen::Index MinSamples(const Settings&, Eigen::Index dims) { return dims + 1; }

std::unique_ptr<ClassDensity> Fit(const ClassRows& x, const Settings&, Rng&, const std::string& what) {
  MeanCovariance ml = MaximumLikelihoodGaussian(x);
  const auto jitter = FirstWorkingJitter(ml.covariance);
  if (!jitter) ThrowNoJitter(what);
  return std::make_unique<GdaDensity>(std::move(ml), *jitter, what);
}

// jitter_scope joint: the first jitter at which every class's factor exists.
// No class works below the largest of their own first jitters, so the
// search starts there.
void Finish(std::span<ClassDensity* const> fitted, const Settings& settings) {
  if (settings.Choice("jitter_scope") != "joint" || fitted.empty()) return;
  std::vector<GdaDensity*> gda;
  size_t from = 0;
  for (ClassDensity* c : fitted) {
    gda.push_back(static_cast<GdaDensity*>(c));
    from = std::max(from, gda.back()->jitter_index());
  }
  for (size_t k = from; k < JitterSchedule().size(); ++k) {
    bool all = true;
    for (GdaDensity* g : gda) all = all && FirstWorkingJitter(g->ml_covariance(), k) == k;
    if (!all) continue;
    for (GdaDensity* g : gda) g->SetJitterIndex(k, "gda (joint jitter)");
    return;
  }
  ThrowNoJitter("gda (joint jitter)");
}

std::unique_ptr<ClassDensity> Load(const ParameterSet& p, Eigen::Index dims, const Settings&,
                                   const std::string& what) {
  auto density = GaussianMixtureDensity::Load(p, dims, what);
  if (density->parameters().weights.size() != 1) {
    ThrowInvalidData(what + ": a gda class has one Gaussian, not " +
                     std::to_string(density->parameters().weights.size()));
  }
  return density;
}

}  // namespace

const EstimatorDefinition& GdaEstimator() {
  static const EstimatorDefinition definition{
      "gda", "one full-covariance maximum-likelihood Gaussian per class with DDU's jitter",
      kGdaSettings, MinSamples, Fit, Load, Finish};
  return definition;
}

}  // namespace calib::density
