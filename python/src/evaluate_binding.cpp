// calib._calib.evaluate: `calib evaluate --json` on detections in memory,
// returning the document the command line writes, as Python objects. It
// follows apps/commands/evaluate.cpp step for step (same grid rule, same
// per-threshold application of each artefact, same labels and sources), and
// the tests hold the two to the same bits.
#include <pybind11/stl.h>

#include <sstream>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/io/detection_json.hpp"
#include "calib/grid.hpp"
#include "options/flag_text.hpp"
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
  if (text) return ParseThresholdGrid(*text, "--thresholds");
  if (artefacts.empty()) return DefaultThresholds();
  std::vector<double> grid;
  for (const auto& f : artefacts.front().first->a.fits) grid.push_back(f.threshold);
  return grid;
}

nlohmann::json EvaluateToJson(const DetectionsHandle& det, const std::string& part_text,
                              const std::optional<std::string>& thresholds_text,
                              double calib_fraction, const std::string& mca_variant,
                              const std::vector<NamedArtefact>& artefacts, bool keep_curves,
                              const std::optional<double>& detection_fit) {
  const Part part = ParsePart(part_text, "--part");
  const std::vector<double> thresholds = GridOf(thresholds_text, artefacts);
  for (const auto& [h, name] : artefacts) RequireFitsAt(h->a, name, thresholds);
  if (!(calib_fraction >= 0.0 && calib_fraction <= 1.0)) {
    ThrowUsage("--calib-fraction: " + std::to_string(calib_fraction) + " is outside [0, 1]");
  }
  EvaluationOptions options;
  options.mca_variant = app::ParseMcaVariant(mca_variant, "--mca-variant");
  options.keep_curves = keep_curves;

  const Detections& d = det.d;
  const auto rows = SelectPart(d.sample, part, calib_fraction);
  const EvaluationInput input = MakeEvaluationInput(d, rows);
  const std::string source = det.Source();
  const EvaluationRows evaluated{d, source, rows};
  const Evaluation e = EvaluateOnGrid(input, evaluated, nullptr, "", thresholds, options);
  std::vector<Evaluation> calibrated;
  for (const auto& [h, name] : artefacts) {
    CheckSameClasses(h->a, d, source);
    // The family an artefact leaves alone is the detector's, from e (as in
    // calib evaluate).
    calibrated.push_back(EvaluateOnGrid(input, evaluated, &h->a, name, thresholds, options, &e));
  }

  // Detection quality where the detections keep their ground truth (as in
  // calib evaluate).
  std::optional<DetectionInput> detection_input;
  std::string detection_absent;
  if (det.truth) {
    detection_input = MakeDetectionInput(d, *det.truth, rows, part, calib_fraction, source, &detection_absent);
  }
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

  io::EvaluationContext ctx;
  ctx.path = det.path;
  ctx.sha256 = det.sha256;
  ctx.part = std::string(PartName(part));
  ctx.calib_fraction = calib_fraction;
  ctx.n_detections = static_cast<Eigen::Index>(rows.size());
  ctx.label = "uncalibrated";
  ctx.confidence_source = input.confidence_source;
  ctx.variance_source = input.variance_source;
  ctx.regression_absent_reason = input.regression_absent_reason;
  ctx.mca_variant = mca_variant;
  nlohmann::json out = io::EvaluationToJson(e, d.class_names, ctx);
  if (detection.input) out["detection"] = io::DetectionQualityToJson(detection.detector, detection.input->score_source);
  if (artefacts.empty()) return out;
  nlohmann::json results = nlohmann::json::array({out});
  for (size_t k = 0; k < artefacts.size(); ++k) {
    const Artefact& a = artefacts[k].first->a;
    const std::string& name = artefacts[k].second;
    io::EvaluationContext c = ctx;
    c.label = ArtefactLabel(a);
    if (a.task() == Task::kClassification) {
      c.confidence_source = "artefact " + name;
    } else {
      c.variance_source = "artefact " + name;
    }
    nlohmann::json r = io::EvaluationToJson(calibrated[k], d.class_names, c);
    if (detection.input) {
      r["detection"] = io::DetectionQualityToJson(
          detection.artefacts[k], a.task() == Task::kClassification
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
  return out;
}

}  // namespace

void RegisterEvaluate(py::module_& m) {
  m.def(
      "evaluate",
      [](const DetectionsHandle& det, const std::string& part,
         const std::optional<std::string>& thresholds, double calib_fraction,
         const std::string& mca_variant, const std::vector<NamedArtefact>& artefacts,
         bool keep_curves, const std::optional<double>& detection_fit) {
        nlohmann::json out;
        {
          py::gil_scoped_release unlocked;
          out = EvaluateToJson(det, part, thresholds, calib_fraction, mca_variant, artefacts,
                               keep_curves, detection_fit);
        }
        return JsonToPython(out);
      },
      py::arg("detections"), py::arg("part"), py::arg("thresholds"), py::arg("calib_fraction"),
      py::arg("mca_variant"), py::arg("artefacts"), py::arg("keep_curves"),
      py::arg("detection_fit") = std::nullopt);
}

}  // namespace calib::python
