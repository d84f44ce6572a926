// Pieces shared by the classification and regression fits over a threshold
// grid (private to fitters/).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/detections.hpp"
#include "calib/fitters/fit_classification.hpp"

namespace calib::fit_internal {

// The seed of one fit (threshold, class, output; -1 for global / all),
// a splitmix64 hash, so that results do not depend on the order fits run in.
std::uint64_t DeriveFitSeed(std::uint64_t seed, size_t threshold_index, int label, int output = -1);

// The settings of the chosen route, recorded in every fit record. `polish`
// names the polish that runs ("ceres", "LD_LBFGS" or "none"). auto on a
// smooth objective records its local solver and starts; on another, the
// caller records the search it runs.
void AddRouteSettings(Fitter fitter, const DeOptions& de, const NloptOptions& nlopt,
                      const CeresOptions& ceres, const MultiStartOptions& multi_start, bool smooth,
                      Settings* settings);

// Loads the Ceres module now when the route refines with Ceres (the ceres
// fitter, or de with its polish on a smooth objective), so that a missing
// module fails the fit before any work rather than at its first polish.
void LoadCeresIfUsed(Fitter fitter, const DeOptions& de, bool smooth);

// Rows of `rows` whose detector score sigmoid(logit) is at least t.
std::vector<Eigen::Index> RowsAtThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                          double t);

// Standardised density deviations of `selected` (DESIGN section 4): z_dens as
// is where the file has it, else per-class statistics of `selected`, stored
// in `fit`.
std::vector<double> StandardiseDensity(const Detections& d, const std::vector<Eigen::Index>& selected,
                                       ThresholdFit* fit);

// Records in `a` the density model that scored its fits' density, where
// they take z from a scored density (z source "model").
void RecordDensityModel(const Detections& d, Artefact* a);

// The rows one fit uses: all of a threshold's (label -1) or one class's,
// with their standardised density.
struct FitRows {
  int label = -1;
  std::vector<Eigen::Index> rows;
  std::vector<double> z;
};

// A threshold's fits before they run: its ThresholdFit with threshold, n,
// density and, class-wise, every class's n and fallback filled in; and the
// rows of each fit to run, the global one first, then the classes fitted
// (at least min_samples rows) in class order.
struct ThresholdPlan {
  ThresholdFit fit;
  std::vector<FitRows> groups;
};

// Class-wise: the classes of `all` (rows with their z) into plan->groups
// after the global group, and each class's n and fallback (fewer than
// `min_samples` rows) into plan->fit.classes.
void SplitByClass(const Detections& d, const FitRows& all, int min_samples, ThresholdPlan* plan);

// Puts one fit's calibrator and record where its label belongs: the
// threshold's global ones (label -1) or class `label`'s.
void PlaceFit(int label, ParameterSet set, FitRecord record, ThresholdFit* fit);

// Class-wise, once every fit of the threshold has run: fallback classes get
// the global set; the records of the classes fitted are added, in class
// order, to fit->fit (the global record), whose objective_value becomes the
// row-weighted mean over the classes fitted.
void FinishClasswise(ThresholdFit* fit);

// One task of a grid: the fit of group `group` of threshold `threshold`'s
// plan, for one output (-1: a classification fit, which has one).
struct GridTask {
  size_t threshold = 0;
  size_t group = 0;
  int output = -1;
};

// Whether `global` can stand for the global fits of class-wise `plans`
// (ClassificationFitOptions::global_fits): a global-scope artefact of the
// same method, gamma, input and classes (`header` holds those of the
// artefact being fitted), over the same thresholds, and at each threshold
// with the same rows (n), density statistics, seed (from `seed`) and
// settings in its record. A class-wise fit's global fit is then the same
// fit, bit for bit: both are seeded by (threshold, label -1) alone.
bool CanReuseGlobal(const Artefact& global, const Artefact& header,
                    const std::vector<ThresholdPlan>& plans, const Settings& settings,
                    std::uint64_t seed);

// Class-wise with a reusable global artefact: its fit and record at each
// threshold placed as the plans' global ones (label -1).
void PlaceReusedGlobal(const Artefact& global, std::vector<ThresholdPlan>* plans);

// plan(k) for every threshold index k < count (in parallel when `parallel`;
// a kFitFailed error is prefixed with `path`, the file the fit runs on).
std::vector<ThresholdPlan> PlanGrid(size_t count, bool parallel, const std::string& path,
                                    const std::function<ThresholdPlan(size_t)>& plan);

// Every fit of the plans in the artefact's canonical order: threshold, then
// group (global, classes), then output (0..outputs-1, or -1 alone when
// outputs is 0); without the global groups when `skip_global` (they are
// reused, PlaceReusedGlobal).
std::vector<GridTask> GridTasks(const std::vector<ThresholdPlan>& plans, int outputs,
                                bool skip_global = false);

// Runs fit(i) for every task i of `tasks` as independent tasks, the largest
// expected cost first (`cost` of the task's rows), or in order when not
// `parallel` (RunLargestFirst, docs/choices.md "Scheduling"); the error of
// the first failing task in canonical order is rethrown, a kFitFailed one
// prefixed with `path`. The callers write each result into a slot of its
// own and assemble the artefact in canonical order afterwards, so the
// artefact does not depend on the thread count.
void RunGridTasks(const std::vector<GridTask>& tasks, const std::vector<ThresholdPlan>& plans,
                  const std::function<double(std::int64_t)>& cost, bool parallel,
                  const std::string& path, const std::function<void(size_t)>& fit);

// The auto route's warm starts: the tasks of `tasks` (in canonical order)
// as chains, one per (group label, output), each in threshold order, so that
// a fit can start from the previous threshold's optimum of its chain.
std::vector<std::vector<size_t>> ThresholdChains(const std::vector<GridTask>& tasks,
                                                 const std::vector<ThresholdPlan>& plans);

// RunGridTasks over chains: each chain runs as one task (its cost the sum of
// its fits'), its fits in order on one thread, fit(task, previous) told the
// chain's previous task (none for the first); then, with `revisit`, back
// down the chain: revisit(task, above) for each task but the last, from the
// second-to-last down, told the task after it. A failing fit stops its chain.
void RunGridChains(const std::vector<std::vector<size_t>>& chains, const std::vector<GridTask>& tasks,
                   const std::vector<ThresholdPlan>& plans, const std::function<double(std::int64_t)>& cost,
                   bool parallel, const std::string& path,
                   const std::function<void(size_t task, const size_t* previous)>& fit,
                   const std::function<void(size_t task, size_t above)>& revisit = {});

// A DE polish that refines from DE's best member and from `start`, keeping
// the better (see docs/fitting.md for why two starts).
PolishFunction TwoStartPolish(std::function<FitResult(const std::vector<double>&)> refine,
                              std::vector<double> start);

}  // namespace calib::fit_internal
