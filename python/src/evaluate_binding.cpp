// calib._calib.evaluate: `calib evaluate --json` on detections in memory,
// returning the document the command line writes, as Python objects. It
// follows apps/commands/evaluate.cpp step for step (same grid rule, same
// per-threshold application of each artefact, same labels and sources), and
// the tests hold the two to the same bits.
#include <pybind11/stl.h>

#include <sstream>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_bootstrap.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/evaluate_detection_bootstrap.hpp"
#include "calib/io/detection_json.hpp"
#include "calib/grid.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "options/flag_text.hpp"
#include "settings_binding.hpp"
#include "calib/io/bootstrap_json.hpp"
#include "calib/io/evaluation_json.hpp"
#include "calib/split.hpp"
#include "detections_handle.hpp"
#include "json_convert.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

// An artefact and the name it is recorded under (its path, as the command
// line records the --artefact text).
using NamedArtefact = std::pair<std::shared_ptr<ArtefactHandle>, std::string>;

std::string ArtefactLabel(const Artefact& a) {
  std::ostringstream s;
  s << (a.task() == Task::kClassification ? "cls " : "reg ") << a.MethodName() << " " << ScopeName(a.scope);
  if (a.DensityAware()) s << " g=" << a.gamma;
  return s.str();
}

std::vector<double> GridOf(const std::optional<std::string>& text,
                           const std::vector<NamedArtefact>& artefacts) {
  if (text) return ParseThresholdGrid(*text, "thresholds");
  if (artefacts.empty()) return DefaultThresholds();
  std::vector<double> grid;
  for (const auto& f : artefacts.front().first->a.fits) grid.push_back(f.threshold);
  return grid;
}

// The evaluation's settings, checked by the fit settings' table as
// calib.fit's are (settings_binding.hpp); None for thresholds is the first
// artefact's grid, else the paper's.
struct EvaluateSettings {
  Part part = Part::kAll;
  std::optional<std::string> thresholds;
  double calib_fraction = 0.4;
  std::string mca_variant;
};

EvaluateSettings SettingsOf(py::handle part, py::handle thresholds, py::handle calib_fraction,
                            py::handle mca_variant) {
  const auto text = [](std::string_view name, py::handle v) {
    return std::get<std::string>(
        CheckedSetting(FitSettingNamed(name), SettingInputOf(FitSettingNamed(name), v), Spelling::kKeyword));
  };
  EvaluateSettings s;
  s.part = ParsePart(text("part", part), "part");
  if (!thresholds.is_none()) s.thresholds = text("thresholds", thresholds);
  s.calib_fraction =
      CheckedReal("calib-fraction", SettingInputOf(FitSettingNamed("calib-fraction"), calib_fraction), Spelling::kKeyword);
  s.mca_variant = text("mca-variant", mca_variant);
  ParseMcaVariant(s.mca_variant, "mca_variant");
  return s;
}

// The bootstrap as calib.evaluate asks for it: B drawn resamples (seeded),
// or given ones (the debug route: a reference implementation's), with or
// without every resample's figures in the result.
struct BootstrapRequest {
  int replicates = 0;  // 0: none
  std::optional<std::vector<std::vector<std::int64_t>>> draws;
  double confidence = 0.95;
  std::string interval = "percentile";
  std::uint64_t seed = 0;
  bool with_replicates = false;
};

nlohmann::json EvaluateToJson(const DetectionsHandle& det, const EvaluateSettings& settings,
                              const std::vector<NamedArtefact>& artefacts, bool keep_curves,
                              const std::optional<double>& detection_fit, const BootstrapRequest& request) {
  const Part part = settings.part;
  const double calib_fraction = settings.calib_fraction;
  const std::string& mca_variant = settings.mca_variant;
  const std::vector<double> thresholds = GridOf(settings.thresholds, artefacts);
  for (const auto& [h, name] : artefacts) RequireFitsAt(h->a, name, thresholds);
  EvaluationOptions options;
  options.mca_variant = ParseMcaVariant(mca_variant, "mca_variant");
  options.keep_curves = keep_curves;

  const Detections& d = det.d;
  const auto rows = app::SelectNonEmptyPart(d.sample, part, calib_fraction, "calib_fraction", det.Source());
  const std::string source = det.Source();
  // Detection quality where the detections keep their ground truth (as in
  // calib evaluate); its samples are frames of the resamples too.
  std::optional<DetectionInput> detection_input;
  std::string detection_absent;
  if (det.truth) {
    detection_input = MakeDetectionInput(d, *det.truth, rows, part, calib_fraction, source, &detection_absent);
  }
  const std::vector<std::int64_t> truth_frames = GroundTruthFrames(detection_input);
  std::optional<EvaluateBootstrap> boot;
  BootstrapOptions o;
  o.replicates = request.replicates;
  o.confidence = request.confidence;
  o.interval = app::ParseIntervalKind(request.interval, "--interval");
  o.seed = request.seed;
  if (request.draws) {
    boot.emplace(d.sample, rows, *request.draws, o, "bootstrap", artefacts.size() + 1, truth_frames);
  } else if (request.replicates > 0) {
    boot.emplace(d.sample, rows, o, artefacts.size() + 1, truth_frames);
  }
  const auto grid_bootstrap = [&](size_t k) -> std::optional<GridBootstrap> {
    if (!boot) return std::nullopt;
    return boot->For(k);
  };
  const EvaluationInput input = MakeEvaluationInput(d, rows);
  const EvaluationRows evaluated{d, source, rows};
  const std::optional<GridBootstrap> own = grid_bootstrap(0);
  const Evaluation e = EvaluateOnGrid(input, evaluated, nullptr, "", thresholds, options, nullptr, own ? &*own : nullptr);
  std::vector<Evaluation> calibrated;
  for (size_t k = 0; k < artefacts.size(); ++k) {
    const auto& [h, name] = artefacts[k];
    CheckSameClasses(h->a, d, source);
    // The family an artefact leaves alone is the detector's, from e (as in
    // calib evaluate).
    const std::optional<GridBootstrap> with = grid_bootstrap(k + 1);
    calibrated.push_back(EvaluateOnGrid(input, evaluated, &h->a, name, thresholds, options, &e, with ? &*with : nullptr));
  }
  std::vector<std::string> labels = {"uncalibrated"};
  std::vector<const Evaluation*> points = {&e};
  std::vector<const Artefact*> given;
  for (size_t k = 0; k < artefacts.size(); ++k) {
    labels.push_back(ArtefactLabel(artefacts[k].first->a));
    points.push_back(&calibrated[k]);
    given.push_back(&artefacts[k].first->a);
  }
  std::vector<EvaluationIntervals> intervals;
  if (boot) intervals = boot->Intervals(points);
  // DESIGN section 14's members of evaluation k's document.
  const auto add_intervals = [&](size_t k, nlohmann::json* doc) {
    if (boot) io::AddIntervalsToJson(intervals[k], request.with_replicates ? &boot->Replicates(k) : nullptr, doc);
  };
  if (detection_fit && artefacts.empty()) {
    ThrowUsage("detection_fit does not apply here: it picks the fit of an artefact, and none is given");
  }
  const double fit_threshold = detection_fit.value_or(thresholds.front());
  std::vector<const Artefact*> artefact_ptrs;
  std::vector<std::string> artefact_names;
  for (const auto& [h, name] : artefacts) {
    artefact_ptrs.push_back(&h->a);
    artefact_names.push_back(name);
  }
  const DetectionResults detection = EvaluateDetectionScores(std::move(detection_input), detection_absent,
                                                            artefact_ptrs, artefact_names, fit_threshold, d, rows);
  std::optional<DetectionBootstrapResults> detection_boot;
  if (boot && detection.input)
    detection_boot = BootstrapDetectionScores(detection, artefact_ptrs, artefact_names, fit_threshold, d, rows, *boot);
  const auto add_bootstrap = [&](nlohmann::json* doc) {
    if (!boot) return;
    (*doc)["comparisons"] =
        io::ComparisonsToJson(boot->Comparisons(given, points), labels,
                              detection_boot ? detection_boot->comparisons : std::vector<DetectionComparison>{});
    (*doc)["bootstrap"] = io::BootstrapRecordToJson(io::BootstrapRecordOf(*boot));
  };
  // The `detection` member of evaluation k's document.
  const auto detection_json = [&](size_t k, const DetectionQuality& q, const std::string& score_source) {
    nlohmann::json j = io::DetectionQualityToJson(q, score_source);
    if (detection_boot)
      io::AddDetectionIntervalsToJson(detection_boot->intervals[k],
                                      request.with_replicates ? &detection_boot->replicates[k] : nullptr, &j);
    return j;
  };

  io::EvaluationContext ctx;
  ctx.path = det.path;
  ctx.sha256 = det.sha256;
  if (!det.source.empty()) ctx.source = nlohmann::json::parse(det.source);
  ctx.part = std::string(PartName(part));
  ctx.calib_fraction = calib_fraction;
  ctx.n_detections = static_cast<Eigen::Index>(rows.size());
  ctx.label = "uncalibrated";
  ctx.confidence_source = input.confidence_source;
  ctx.variance_source = input.variance_source;
  ctx.regression_absent_reason = input.regression_absent_reason;
  ctx.mca_variant = mca_variant;
  nlohmann::json out = io::EvaluationToJson(e, d.class_names, ctx);
  add_intervals(0, &out);
  if (detection.input) out["detection"] = detection_json(0, detection.detector, detection.input->score_source);
  if (artefacts.empty()) {
    add_bootstrap(&out);
    return out;
  }
  nlohmann::json results = nlohmann::json::array({out});
  for (size_t k = 0; k < artefacts.size(); ++k) {
    const Artefact& a = artefacts[k].first->a;
    const std::string& name = artefacts[k].second;
    io::EvaluationContext c = ctx;
    c.label = labels[k + 1];
    if (a.task() == Task::kClassification) {
      c.confidence_source = "artefact " + name;
    } else {
      c.variance_source = "artefact " + name;
    }
    nlohmann::json r = io::EvaluationToJson(calibrated[k], d.class_names, c);
    add_intervals(k + 1, &r);
    if (detection.input) {
      r["detection"] = detection_json(
          k + 1, detection.artefacts[k], a.task() == Task::kClassification
                                      ? "artefact " + name + " at threshold " + std::to_string(fit_threshold)
                                      : detection.input->score_source);
    }
    r["artefact"] = {{"path", name},
                     {"task", std::string(TaskName(a.task()))},
                     {"method", std::string(a.MethodName())},
                     {"scope", std::string(ScopeName(a.scope))},
                     {"gamma", a.gamma}};
    results.push_back(std::move(r));
  }
  out = results[1];
  if (artefacts.size() > 1) out["results"] = results;
  add_bootstrap(&out);
  return out;
}

}  // namespace

void RegisterEvaluate(py::module_& m) {
  m.def(
      "evaluate",
      [](const DetectionsHandle& det, py::handle part, py::handle thresholds, py::handle calib_fraction,
         py::handle mca_variant, const std::vector<NamedArtefact>& artefacts, bool keep_curves,
         const std::optional<double>& detection_fit, int bootstrap,
         std::optional<std::vector<std::vector<std::int64_t>>> draws, double confidence,
         const std::string& interval, std::uint64_t seed, bool with_replicates) {
        const EvaluateSettings settings = SettingsOf(part, thresholds, calib_fraction, mca_variant);
        const BootstrapRequest request{bootstrap, std::move(draws), confidence, interval, seed, with_replicates};
        nlohmann::json out;
        {
          py::gil_scoped_release unlocked;
          out = EvaluateToJson(det, settings, artefacts, keep_curves, detection_fit, request);
        }
        return JsonToPython(out);
      },
      py::arg("detections"), py::arg("part"), py::arg("thresholds"), py::arg("calib_fraction"),
      py::arg("mca_variant"), py::arg("artefacts"), py::arg("keep_curves"), py::arg("detection_fit"),
      py::arg("bootstrap"), py::arg("draws"), py::arg("confidence"), py::arg("interval"), py::arg("seed"),
      py::arg("replicates"));
}

}  // namespace calib::python
