#include <iostream>
#include <sstream>

#include "calib/artefact.hpp"
#include "calib/evaluate_bootstrap.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/evaluate_detection_bootstrap.hpp"
#include "calib/io/detection_json.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/grid.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/bootstrap_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/evaluation_json.hpp"
#include "calib/split.hpp"
#include "commands/bootstrap_flags.hpp"
#include "commands/bootstrap_table.hpp"
#include "commands/commands.hpp"
#include "commands/detection_table.hpp"
#include "commands/heap_policy.hpp"
#include "commands/source_flags.hpp"
#include "commands/table.hpp"
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct EvaluateFlags {
  SourceFlags source;
  std::string part = "all";
  double calib_fraction = 0.4;
  std::optional<std::string> thresholds;  // default: the artefact's grid, else the paper's
  std::vector<std::string> artefacts;
  std::string json;
  std::string mca_variant = "design";
  bool no_curves = false;
  BootstrapFlags bootstrap;  // the frame bootstrap (DESIGN section 14)
  std::optional<double> detection_fit;  // default: the grid's lowest threshold
};

std::string GridSummary(const std::vector<double>& grid) {
  std::ostringstream s;
  s << grid.size() << " threshold" << (grid.size() == 1 ? "" : "s");
  if (!grid.empty()) s << " from " << grid.front() << " to " << grid.back();
  return s.str();
}

std::string ArtefactLabel(const Artefact& a) {
  std::ostringstream s;
  s << (a.task() == Task::kClassification ? "cls " : "reg ") << a.MethodName() << " " << ScopeName(a.scope);
  if (a.DensityAware()) s << " g=" << a.gamma;
  return s.str();
}

int RunEvaluate(const EvaluateFlags& flags) {
  // The input's columns (and a raw source's, once matched) are freed as the
  // evaluation's are gathered: kept in the heap, their pages serve those.
  KeepFreedMemoryForReuse();
  const Part part = ParsePart(flags.part, "--part");
  if (flags.no_curves && flags.json.empty())
    ThrowUsage("--no-curves does not apply here: it leaves the curves out of --json, which is not given");
  RefuseOutputOverSource(flags.json, "--json", flags.source);
  const std::string& data = flags.source.data;
  for (const auto& path : flags.artefacts) RefuseOutputOverInput(flags.json, "--json", path, "--artefact");
  EvaluationOptions options;
  options.mca_variant = ParseMcaVariant(flags.mca_variant, "--mca-variant");
  options.keep_curves = !flags.no_curves;
  std::vector<Artefact> artefacts;
  for (const auto& path : flags.artefacts) artefacts.push_back(io::ReadArtefact(path));
  const std::vector<double> thresholds =
      flags.thresholds ? ParseThresholdGrid(*flags.thresholds, "--thresholds")
      : artefacts.empty() ? DefaultThresholds()
                          : [&] {
                              std::vector<double> grid;
                              for (const auto& f : artefacts.front().fits) grid.push_back(f.threshold);
                              return grid;
                            }();
  for (size_t k = 0; k < artefacts.size(); ++k) RequireFitsAt(artefacts[k], flags.artefacts[k], thresholds);

  // Only what is measured is read: artefacts also need the inputs of their
  // maps (ego distance, density).
  io::ReadOptions read;
  // Float32 boxes stay float32: the metrics and the variance maps widen each
  // value exactly as they read it.
  read.float32_boxes = true;
  // The ego distance and the density only where an artefact's map reads
  // them.
  read.datasets.ego_dist = read.datasets.density = read.datasets.z_dens = false;
  for (const Artefact& a : artefacts) {
    read.datasets.ego_dist = read.datasets.ego_dist || a.traits().uses_ego_distance;
    read.datasets.density = read.datasets.z_dens = read.datasets.density || a.traits().density_aware;
  }
  // The JSON names its input by hash: computed while the guarded child
  // reads (commands/fit.cpp). The ground truth comes with a matched file
  // (/ground_truth) or a raw source, for detection quality.
  io::DetectionsRequest request;
  request.datasets = read.datasets;
  request.float32_boxes = read.float32_boxes;
  request.truth = true;
  request.hash = !flags.json.empty();
  io::LoadedDetections loaded = io::LoadDetections(SourceOf(flags.source), request);
  Detections d = std::move(loaded.detections);
  const std::string sha256 = std::move(loaded.sha256);
  const auto rows = SelectNonEmptyPart(d.sample, part, flags.calib_fraction, "--calib-fraction", data);
  // Detection quality's inputs are gathered before the evaluation input
  // takes the detections' arrays.
  std::optional<DetectionInput> detection_input;
  std::string detection_absent;
  if (loaded.truth) {
    detection_input = MakeDetectionInput(d, *loaded.truth, rows, part, flags.calib_fraction, data, &detection_absent);
    loaded.truth.reset();
  }
  // The resamples, of the part's frames (those of its ground truth too):
  // before the input takes `sample`.
  const BootstrapOptions bootstrap_options = BootstrapOptionsOf(flags.bootstrap);
  std::optional<EvaluateBootstrap> boot;
  if (flags.bootstrap.bootstrap > 0) boot.emplace(d.sample, rows, bootstrap_options, artefacts.size() + 1, GroundTruthFrames(detection_input));
  const auto grid_bootstrap = [&](size_t k) -> std::optional<GridBootstrap> {
    if (!boot) return std::nullopt;
    return boot->For(k);
  };
  const double fit_threshold = flags.detection_fit.value_or(thresholds.front());
  if (flags.detection_fit && artefacts.empty()) {
    ThrowUsage("--detection-fit does not apply here: it picks the fit of an --artefact, and none is given");
  }
  for (size_t k = 0; k < artefacts.size() && flags.detection_fit; ++k) {
    if (artefacts[k].FitAt(fit_threshold) == nullptr) {
      ThrowUsage("--detection-fit: " + flags.artefacts[k] + " has no fit at threshold " + std::to_string(fit_threshold) +
                 "; give one of its grid's thresholds");
    }
  }
  // The input takes the detections' arrays rather than copying them, but for
  // those the artefacts read again (their maps' inputs).
  ArtefactInputs keep;
  for (const Artefact& a : artefacts)
    (a.task() == Task::kClassification ? keep.confidence_maps : keep.variance_maps) = true;
  const EvaluationInput input = MakeEvaluationInput(d, rows, keep);
  const EvaluationRows evaluated{d, data, rows};
  const std::optional<GridBootstrap> own = grid_bootstrap(0);
  const Evaluation e = EvaluateOnGrid(input, evaluated, nullptr, "", thresholds, options, nullptr, own ? &*own : nullptr);
  std::vector<Evaluation> calibrated;
  for (size_t k = 0; k < artefacts.size(); ++k) {
    CheckSameClasses(artefacts[k], d, data);
    // The family an artefact leaves alone is the detector's, from e.
    const std::optional<GridBootstrap> with = grid_bootstrap(k + 1);
    calibrated.push_back(EvaluateOnGrid(input, evaluated, &artefacts[k], flags.artefacts[k], thresholds, options,
                                        &e, with ? &*with : nullptr));
  }
  std::vector<std::string> labels = {"uncalibrated"};
  std::vector<const Evaluation*> points = {&e};
  std::vector<const Artefact*> given;
  for (size_t k = 0; k < artefacts.size(); ++k) {
    labels.push_back(ArtefactLabel(artefacts[k]));
    points.push_back(&calibrated[k]);
    given.push_back(&artefacts[k]);
  }
  std::vector<PairedComparison> comparisons;
  std::vector<EvaluationIntervals> intervals;
  io::BootstrapRecord record;
  if (boot) {
    intervals = boot->Intervals(points);
    comparisons = boot->Comparisons(given, points);
    record = io::BootstrapRecordOf(*boot);
  }

  std::vector<const Artefact*> artefact_ptrs;
  for (const Artefact& a : artefacts) artefact_ptrs.push_back(&a);
  const DetectionResults detection = EvaluateDetectionScores(std::move(detection_input), detection_absent,
                                                            artefact_ptrs, flags.artefacts, fit_threshold, d, rows);
  std::optional<DetectionBootstrapResults> detection_boot;
  if (boot && detection.input)
    detection_boot = BootstrapDetectionScores(detection, artefact_ptrs, flags.artefacts, fit_threshold, d, rows, *boot);

  io::EvaluationContext ctx;
  ctx.path = data;
  ctx.source = io::SourceRecord(loaded, request.match);
  ctx.part = std::string(PartName(part));
  ctx.calib_fraction = flags.calib_fraction;
  ctx.n_detections = static_cast<Eigen::Index>(rows.size());
  ctx.label = "uncalibrated";
  ctx.confidence_source = input.confidence_source;
  ctx.variance_source = input.variance_source;
  ctx.regression_absent_reason = input.regression_absent_reason;
  ctx.mca_variant = flags.mca_variant;

  const bool json_to_stdout = flags.json == "-";
  if (!json_to_stdout) {
    std::cout << "calib evaluate: " << data << (loaded.raw() ? " (matched on the fly)" : "") << " (part " << ctx.part << ", "
              << rows.size() << " detections, " << GridSummary(thresholds) << ")\n"
              << "confidence: "
              << (input.confidence_source == "logit" ? "sigmoid(logit)" : "score_calibrated")
              << ", variances: " << input.variance_source
              << ", MCA: " << flags.mca_variant << "\n"
              << "figures: mean over thresholds; the last row averages the classes present "
                 "with equal weight; dets/TPs at the lowest threshold\n\n";
    if (artefacts.empty()) {
      PrintEvaluationTable(std::cout, e, d.class_names);
    } else {
      PrintComparisonTables(std::cout, labels, points, d.class_names);
    }
    if (boot) {
      PrintIntervalTable(std::cout, labels, points, intervals, record);
      PrintPairedComparisons(std::cout, comparisons, labels, boot->confidence());
    }
    if (!input.regression_absent_reason.empty()) {
      std::cout << "\nregression metrics absent: " << input.regression_absent_reason << "\n";
    }
    if (detection.input) {
      PrintDetectionTable(std::cout, detection.detector, detection.input->score_source);
      if (!artefacts.empty()) {
        std::vector<std::string> labels = {"uncalibrated (" + detection.input->score_source + ")"};
        std::vector<const DetectionQuality*> all = {&detection.detector};
        for (size_t k = 0; k < artefacts.size(); ++k) {
          labels.push_back(ArtefactLabel(artefacts[k]));
          all.push_back(&detection.artefacts[k]);
        }
        PrintDetectionComparison(std::cout, labels, all);
      }
      if (detection_boot) {
        std::vector<const DetectionQuality*> all = {&detection.detector};
        for (const DetectionQuality& q : detection.artefacts) all.push_back(&q);
        PrintDetectionIntervals(std::cout, labels, all, detection_boot->intervals, detection_boot->comparisons,
                                boot->confidence());
      }
    } else if (!detection.absent_reason.empty()) {
      std::cout << "\ndetection quality absent: " << detection.absent_reason << "\n";
    }
  }
  if (!flags.json.empty()) {
    ctx.sha256 = sha256;
    nlohmann::json out = io::EvaluationToJson(e, d.class_names, ctx);
    if (boot) io::AddIntervalsToJson(intervals[0], nullptr, &out);
    if (detection.input) {
      out["detection"] = io::DetectionQualityToJson(detection.detector, detection.input->score_source);
      if (detection_boot) io::AddDetectionIntervalsToJson(detection_boot->intervals[0], nullptr, &out["detection"]);
    }
    if (!artefacts.empty()) {
      nlohmann::json results = nlohmann::json::array({out});
      for (size_t k = 0; k < artefacts.size(); ++k) {
        io::EvaluationContext c = ctx;
        c.label = ArtefactLabel(artefacts[k]);
        if (artefacts[k].task() == Task::kClassification) {
          c.confidence_source = "artefact " + flags.artefacts[k];
        } else {
          c.variance_source = "artefact " + flags.artefacts[k];
        }
        nlohmann::json r = io::EvaluationToJson(calibrated[k], d.class_names, c);
        if (boot) io::AddIntervalsToJson(intervals[k + 1], nullptr, &r);
        if (detection.input) {
          const bool reranked = artefacts[k].task() == Task::kClassification;
          nlohmann::ordered_json q = io::DetectionQualityToJson(
              detection.artefacts[k],
              reranked ? "artefact " + flags.artefacts[k] + " at threshold " + std::to_string(fit_threshold)
                       : detection.input->score_source);
          r["detection"] = q;
          if (detection_boot)
            io::AddDetectionIntervalsToJson(detection_boot->intervals[k + 1], nullptr, &r["detection"]);
        }
        r["artefact"] = {{"path", flags.artefacts[k]},
                         {"task", std::string(TaskName(artefacts[k].task()))},
                         {"method", std::string(artefacts[k].MethodName())},
                         {"scope", std::string(ScopeName(artefacts[k].scope))},
                         {"gamma", artefacts[k].gamma}};
        results.push_back(std::move(r));
      }
      out = results[1];
      if (artefacts.size() > 1) out["results"] = results;
    }
    if (boot) {
      out["comparisons"] = io::ComparisonsToJson(
          comparisons, labels, detection_boot ? detection_boot->comparisons : std::vector<DetectionComparison>{});
      out["bootstrap"] = io::BootstrapRecordToJson(record);
    }
    const std::string text = out.dump(1) + "\n";
    if (json_to_stdout) {
      std::cout << text;
    } else {
      io::WriteTextAtomically(flags.json, text);
      std::cout << "\nwrote " << flags.json << "\n";
    }
  }
  return 0;
}

}  // namespace

Command RegisterEvaluate(CLI::App& app) {
  auto flags = std::make_shared<EvaluateFlags>();
  AddSourceFlags(app, flags->source, "the detections to measure");
  app.add_option("--part", flags->part, "calib, test or all (the sequential split by sample)")
      ->capture_default_str();
  app.add_option("--calib-fraction", flags->calib_fraction,
                 "share of the samples that form the calibration part, in (0, 1)")
      ->check(SettingValidator("calib-fraction"))
      ->capture_default_str();
  app.add_option("--thresholds", flags->thresholds,
                 "GRID: 0.3, 0.1,0.3 or 0.05:0.60:0.05 (default: the first artefact's grid, "
                 "else 0.05:0.60:0.05)");
  app.add_option("--artefact", flags->artefacts,
                 "artefact(s) to apply at each threshold, compared side by side");
  app.add_option("--json", flags->json, "write machine-readable results to OUT, or - for stdout");
  app.add_option("--mca-variant", flags->mca_variant, "design or uncertainty-toolbox")
      ->capture_default_str();
  app.add_option("--detection-fit", flags->detection_fit,
                 "the threshold whose fit calibrates the scores that detection quality ranks, for files with "
                 "/ground_truth (default: the lowest of the grid)")
      ->check(RealIn(0.0, false, 1.0, false));
  app.add_flag("--no-curves", flags->no_curves,
               "leave reliability bins and coverage curves out of --json");
  AddBootstrapFlags(app, &flags->bootstrap);
  return [flags]() { return RunEvaluate(*flags); };
}

}  // namespace calib::app
