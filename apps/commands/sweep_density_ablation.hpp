// calib sweep --density-estimators gda,gmm,flow: the paper's estimator
// ablation. For each estimator, a density model fitted on the training
// features (--train-features), every split scored with it, and a sub-sweep
// of the density-aware methods on the scored splits into
// DIR/estimators/<name>/ (a sweep folder of its own, with its manifest).
// The model and the scored splits are kept by a record of what made them,
// as the match cache keeps matched splits; the sub-sweep keeps its results
// by fingerprint, as every sweep does (the scored files' sha256 covers the
// density, and the density names its model's sha256).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/density/estimator.hpp"
#include "commands/sweep_inputs.hpp"

namespace calib::app {

struct DensityAblationFlags {
  std::string estimators;                  // --density-estimators; empty: no ablation
  std::string train_features;              // --train-features
  std::optional<std::string> flow_epochs;     // --flow-epochs (flow's --epochs)
  std::optional<std::string> gmm_components;  // --gmm-components (gmm's --n-components)
  std::optional<std::string> gammas;       // --ablation-gamma; absent: the tasks' default gammas
  std::optional<std::string> methods;      // --ablation-methods; absent: every density-aware method swept
  bool Requested() const { return !estimators.empty(); }
};

void AddDensityAblationFlags(CLI::App& app, DensityAblationFlags* flags);

// What the ablation runs, checked before any work starts.
struct DensityAblationPlan {
  struct Estimator {
    const density::EstimatorDefinition* definition = nullptr;
    density::Settings settings;  // the defaults, with the sweep's setting flags
  };
  std::vector<Estimator> estimators;
  std::string methods;  // the sub-sweeps' --methods: the density-aware ones
};

// Usage errors (naming the flag) for an unknown or repeated estimator, a
// missing --train-features, --flow-epochs without flow or --gmm-components
// without gmm (or either not a plain number in its setting's range),
// ablation flags without --density-estimators, no density-aware method
// among `density_aware_methods` (cls:NAME,reg:NAME,... of the sweep's jobs),
// and an --ablation-methods item that is not one of them.
// A results JSON among `inputs` is refused too (its queries are not scored).
DensityAblationPlan PlanDensityAblation(const DensityAblationFlags& flags, const std::string& density_aware_methods,
                                        const SweepSourceFlags& inputs);

// The flags as the sweep's manifest records them (calib report reads the
// estimators from it).
nlohmann::json DensityAblationSummary(const DensityAblationFlags& flags);

// Runs one sub-sweep: the inputs, the folder and the methods; the sweep's
// other flags as given (the gammas from --ablation-gamma).
using SubSweep = std::function<int(const SweepSourceFlags& inputs, const std::string& out, const std::string& methods,
                                   const std::optional<std::string>& gammas)>;

// After the sweep of `inputs` into `dir` (whose matched raw splits it
// scores): per estimator the model, the scored splits and the sub-sweep.
// Appends a line per model and scored split to DIR/sweep.log.
int RunDensityAblation(const DensityAblationPlan& plan, const DensityAblationFlags& flags,
                       const SweepSourceFlags& inputs, const std::filesystem::path& dir, std::uint64_t seed,
                       const SubSweep& run);

// DIR/estimators/<name>: where an estimator's sub-sweep writes.
std::filesystem::path EstimatorSweepDir(const std::filesystem::path& dir, const std::string& estimator);

}  // namespace calib::app
