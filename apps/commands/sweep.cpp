// calib sweep's flags (sweep_plan.hpp): every method x scope (x gamma)
// fitted on the calibration part of a validation file and evaluated on its
// test part and on shifted files; the run itself is sweep_run.hpp's.
#include <memory>
#include <string>

#include "commands/bootstrap_flags.hpp"
#include "commands/commands.hpp"
#include "calib/error.hpp"
#include "commands/sweep_density_ablation.hpp"
#include "commands/sweep_plan.hpp"
#include "commands/sweep_run.hpp"
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

// The table's value of sweep setting `name`: the text given, else the default.
std::string SweepSettingText(const SweepFlags& f, std::string_view name) {
  const std::string* text = f.settings.Text(name);
  return text ? *text : SettingDefault(FitSettingNamed(name));
}

// Resolves the settings every job shares, checked by the table.
void SweepSettings(SweepFlags* f) {
  f->grid = ParseThresholdGrid(SweepSettingText(*f, "thresholds"), "--thresholds");
  f->calib_fraction = CheckedReal("calib-fraction", SettingInput::Text(SweepSettingText(*f, "calib-fraction")),
                                  Spelling::kFlag);
  f->fitter = SweepSettingText(*f, "fitter");
  ParseFitter(f->fitter, "--fitter");
  f->seed = std::get<std::uint64_t>(CheckedSetting(
      FitSettingNamed("seed"), SettingInput::Text(SweepSettingText(*f, "seed")), Spelling::kFlag));
}


// The jobs' density-aware methods, as --methods names them, each once.
std::string DensityAwareMethods(const SweepFlags& f) {
  std::string density_aware;
  for (const FitJob& job : PlanFits(f)) {
    const bool cls = job.task == Task::kClassification;
    const std::string item = (cls ? "cls:" : "reg:") + job.method;
    if (TraitsOfMethod(job.task, job.method).density_aware &&
        ("," + density_aware + ",").find("," + item + ",") == std::string::npos)
      density_aware += (density_aware.empty() ? "" : ",") + item;
  }
  return density_aware;
}

// The sweep, then with --density-estimators each estimator's sub-sweep of
// the density-aware methods on its scored splits (sweep_density_ablation.hpp).
int RunSweepAndAblation(const SweepFlags& f) {
  const DensityAblationPlan plan = PlanDensityAblation(f.ablation, DensityAwareMethods(f), f.inputs);
  // An estimator's sub-sweep: this sweep's flags on its scored splits.
  auto sub_sweep = [&f](const SweepSourceFlags& inputs, const std::string& out, const std::string& methods,
                        const std::optional<std::string>& gammas) {
    SweepFlags sub = f;
    sub.inputs = inputs;
    sub.out = out;
    sub.methods = methods;
    sub.gammas = gammas;
    sub.ablation = {};
    return sub;
  };
  if (f.ablation.Requested()) {  // its flags checked before any work, as the sweep's
    const SweepFlags sub = sub_sweep(f.inputs, f.out, plan.methods, f.ablation.gammas);
    try {
      RefuseUnusedSweepSettings(sub, PlanFits(sub), ParseFitter(sub.fitter, "--fitter"));
    } catch (const Error& e) {
      ThrowUsage("--density-estimators: the estimators' sweeps of " + plan.methods + ": " + e.what());
    }
  }
  const int status = RunSweep(f);
  if (status != 0 || !f.ablation.Requested()) return status;
  return RunDensityAblation(plan, f.ablation, f.inputs, f.out, f.seed,
                            [&](const SweepSourceFlags& inputs, const std::string& out, const std::string& methods,
                                const std::optional<std::string>& gammas) {
                              return RunSweep(sub_sweep(inputs, out, methods, gammas));
                            });
}

}  // namespace

Command RegisterSweep(CLI::App& app) {
  auto f = std::make_shared<SweepFlags>();
  app.add_option("--data", f->inputs.data,
                 "validation split: fits on its calibration part, evaluates its test part; a detections file, or "
                 "raw predictions (a calib.predictions file, or a nuScenes results JSON with --gt), matched once "
                 "into DIR/matched/")
      ->required();
  app.add_option("--gt", f->inputs.ground_truth, "ground truth of raw --data (as calib match --gt)");
  app.add_option("--query", f->inputs.query, "HDF5 file of the query rows of a results JSON --data");
  app.add_option("--shift", f->inputs.shifts, "shifted splits, each evaluated whole (detections files or raw predictions)");
  app.add_option("--shift-gt", f->inputs.shift_ground_truths,
                 "ground truth of raw --shift files: once (for every one) or once per --shift, in their order");
  app.add_option("--shift-query", f->inputs.shift_queries,
                 "query rows of results JSON --shift files: once, or once per --shift");
  app.add_option("--out", f->out, "results folder (artefacts/, fingerprints/, metrics/, sweep.log)")->required();
  app.add_option("--methods", f->methods, "all, or cls:NAME,reg:NAME,...")->capture_default_str();
  app.add_option("--scopes", f->scopes, "global,classwise")->capture_default_str();
  app.add_option("--gamma", f->gammas,
                 "gammas in [0, 1) for the density-aware methods, e.g. 0.1,0.2,0.3 (default 0.2 cls, 0.3 reg)");
  app.add_option("--jobs", f->jobs, "threads of the sweep: jobs at once, and the fits inside them")->check(IntegerIn(1, 1024))->capture_default_str();
  app.add_option("--shard", f->shard, "K/N: run the K-th of N fixed slices of the jobs")->capture_default_str();
  f->settings.Register(app, {"thresholds", "fitter", "da-ir-search", "seed", "calib-fraction"});
  app.add_flag("--full-curves", f->full_curves,
               "also write every class's reliability bins and coverage curves at every threshold");
  AddBootstrapFlags(app, &f->bootstrap);
  AddRefitFlags(app, &f->refit);
  AddDensityAblationFlags(app, &f->ablation);
  return [f]() {
    SweepSettings(f.get());
    return RunSweepAndAblation(*f);
  };
}

}  // namespace calib::app
