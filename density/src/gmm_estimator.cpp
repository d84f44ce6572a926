// gmm: K full-covariance Gaussians per class by EM (scikit-learn's semantics).
#include <array>

#include "calib/density/gaussian_mixture.hpp"
#include "calib/error.hpp"
#include "estimator_definitions.hpp"

namespace calib::density {
namespace {

const GaussianMixtureOptions kDefaults;

const std::array<SettingSpec, 5> kGmmSettings = {{
    {"n_components", SettingKind::kInteger, static_cast<double>(kDefaults.components), 1, 1000, false,
     {}, {}, "Gaussians per class"},
    {"reg_covar", SettingKind::kReal, kDefaults.reg_covar, 0, 1e6, false, {}, {},
     "added to every covariance's diagonal (scikit-learn's reg_covar)"},
    {"tol", SettingKind::kReal, kDefaults.tol, 0, 1e6, false, {}, {},
     "EM stops when the mean log-likelihood changes by less than this"},
    {"max_iter", SettingKind::kInteger, static_cast<double>(kDefaults.max_iter), 1, 1e6, false, {}, {},
     "at most this many EM iterations"},
    {"n_init", SettingKind::kInteger, static_cast<double>(kDefaults.n_init), 1, 1000, false, {}, {},
     "k-means initialisations, the best fit kept"},
}};

GaussianMixtureOptions OptionsOf(const Settings& s) {
  GaussianMixtureOptions o;
  o.components = static_cast<int>(s.Integer("n_components"));
  o.reg_covar = s.Real("reg_covar");
  o.tol = s.Real("tol");
  o.max_iter = static_cast<int>(s.Integer("max_iter"));
  o.n_init = static_cast<int>(s.Integer("n_init"));
  return o;
}

// As gda's (more queries than features), and one per component at least.
Eigen::Index MinSamples(const Settings& s, Eigen::Index dims) {
  return std::max<Eigen::Index>(dims + 1, s.Integer("n_components"));
}

std::unique_ptr<ClassDensity> Fit(const ClassRows& x, const Settings& s, Rng& rng, const std::string& what) {
  const GaussianMixtureFit fit = FitGaussianMixture(x.Gather(), OptionsOf(s), rng, what);
  auto density = std::make_unique<GaussianMixtureDensity>(fit.parameters, what);
  density->set_notes({{"iterations", static_cast<double>(fit.iterations)},
                      {"converged", fit.converged ? 1.0 : 0.0},
                      {"lower_bound", fit.lower_bound}});
  return density;
}

std::unique_ptr<ClassDensity> Load(const ParameterSet& p, Eigen::Index dims, const Settings& s,
                                   const std::string& what) {
  auto density = GaussianMixtureDensity::Load(p, dims, what);
  if (density->parameters().weights.size() != s.Integer("n_components")) {
    ThrowInvalidData(what + ": holds " + std::to_string(density->parameters().weights.size()) +
                     " components but its settings say n_components = " + s.Text("n_components"));
  }
  return density;
}

}  // namespace

const EstimatorDefinition& GmmEstimator() {
  static const EstimatorDefinition definition{
      "gmm", "K full-covariance Gaussians per class by EM (scikit-learn's GaussianMixture)",
      kGmmSettings, MinSamples, Fit, Load, nullptr};
  return definition;
}

}  // namespace calib::density
