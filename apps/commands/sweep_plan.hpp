// calib sweep's plan: its flags, and the jobs they make (every method x
// scope x gamma, in the canonical order shards slice), with the settings
// each job's fit is built from.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/fitters/fit_classification.hpp"
#include "commands/bootstrap_flags.hpp"
#include "commands/sweep_density_ablation.hpp"
#include "commands/sweep_inputs.hpp"
#include "commands/sweep_refit.hpp"
#include "options/fit_options.hpp"

namespace calib::app {

struct SweepFlags {
  SweepSourceFlags inputs;  // --data, --shift and their raw partners
  std::string out;
  std::string methods = "all";
  std::string scopes = "global,classwise";
  std::optional<std::string> gammas;  // absent: 0.2 for cls, 0.3 for reg
  std::string shard = "1/1";
  int jobs = 1;
  // --thresholds, --fitter, --seed, --da-ir-search and --calib-fraction,
  // from the fit settings' table; the other settings keep their defaults.
  FitSettingFlags settings;
  bool full_curves = false;
  BootstrapFlags bootstrap;  // intervals and paired comparisons in the metrics
  RefitFlags refit;          // the spread of the test figures over refits
  DensityAblationFlags ablation;  // --density-estimators: sub-sweeps per estimator
  // From `settings`, resolved before the run (SweepSettings).
  std::vector<double> grid;
  double calib_fraction = 0.4;
  std::string fitter;
  std::uint64_t seed = 0;
};

struct FitJob {
  Task task;
  std::string method;
  Scope scope;
  double gamma;
  std::string id;  // file stem
};

// The jobs in their canonical order (the order shards slice).
std::vector<FitJob> PlanFits(const SweepFlags& f);

// The traits (calib/maps) of a method the sweep names by task and name.
const maps::MethodTraits& TraitsOfMethod(Task task, const std::string& method);

// The settings of one job: what the sweep was given, its target and gain,
// and its route (--fitter ceres falls back to DE where Ceres cannot fit).
FitSettingInputs JobSettings(const SweepFlags& f, const FitJob& job, Fitter requested);

// A setting given to the sweep that none of its jobs uses is a usage error,
// with the reason the first job gives (--da-ir-search without DA-IR).
void RefuseUnusedSweepSettings(const SweepFlags& f, const std::vector<FitJob>& jobs, Fitter requested);

// What a sweep was asked for, as its manifest shows it to a reader.
nlohmann::json SweepSettingsSummary(const SweepFlags& f, const std::vector<double>& grid);

}  // namespace calib::app
