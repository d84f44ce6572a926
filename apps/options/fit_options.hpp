// How a method is fitted: the flags of `calib fit` that set it, and the one
// function that turns them into the fitters' typed options, shared by
// `calib fit` and `calib sweep` (which runs with these flags' defaults).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"

namespace calib::app {

struct MethodSettingFlags {
  std::string fitter = "auto";
  std::string objective;  // default: nll (cls), mca (reg)
  std::string mca_variant = "design";
  std::uint64_t seed = 0;
  int min_class_samples = 50;
  int hb_bins = 15;
  std::string bounds;
  std::string de_strategy = "best1bin";
  int de_popsize = 15;
  std::string de_mutation = "0.5,1";
  double de_recombination = 0.7;
  double de_tol = 0.01;
  double de_atol = 0.0;
  int de_maxiter = 1000;
  std::string de_init = "latinhypercube";
  std::string de_updating = "immediate";
  std::string de_polish = "ceres";
  std::string nlopt_algorithm = "GN_CRS2_LM";
  std::optional<int> nlopt_maxeval;  // default: 20000 for smooth objectives, 2000 for DA-IR
  std::string da_ir_search = "angle";  // angle or full (FeatureSearch)
  int threads = 0;
};

// Registers the flags above with their accepted ranges (checked by CLI11 as
// it parses them).
void RegisterMethodSettingFlags(CLI::App& app, MethodSettingFlags* f);

// What is fitted: the method (ClsMethod or RegMethod), its scope and gain,
// the grid and the route.
template <typename Method>
struct FitTarget {
  Method method{};
  Scope scope = Scope::kGlobal;
  double gamma = 0.2;
  std::vector<double> thresholds;
  Fitter fitter = Fitter::kAuto;
};
using ClassificationTarget = FitTarget<ClsMethod>;
using RegressionTarget = FitTarget<RegMethod>;

// The default phi_gamma gain: 0.2 for confidences, 0.3 for variances.
constexpr double kDefaultClsGamma = 0.2;
constexpr double kDefaultRegGamma = 0.3;

// The fitters' options, validated (IsValid); a usage Error naming the flag
// otherwise. With `given` (the command line the flags came from), a flag
// given there that the chosen task, method, scope or fitter does not use is
// a usage Error too (instead of being ignored), e.g. --hb-bins with
// --method TS.
ClassificationFitOptions MakeClassificationFitOptions(const MethodSettingFlags& f,
                                                      const ClassificationTarget& target,
                                                      const CLI::App* given = nullptr);
RegressionFitOptions MakeRegressionFitOptions(const MethodSettingFlags& f, const RegressionTarget& target,
                                              const CLI::App* given = nullptr);

}  // namespace calib::app
