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
#include "calib/grid.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "options/flag_text.hpp"
#include "settings_binding.hpp"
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

nlohmann::json EvaluateToJson(const DetectionsHandle& det, const EvaluateSettings& settings,
                              const std::vector<NamedArtefact>& artefacts, bool keep_curves) {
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
      [](const DetectionsHandle& det, py::handle part, py::handle thresholds, py::handle calib_fraction,
         py::handle mca_variant, const std::vector<NamedArtefact>& artefacts, bool keep_curves) {
        const EvaluateSettings settings = SettingsOf(part, thresholds, calib_fraction, mca_variant);
        nlohmann::json out;
        {
          py::gil_scoped_release unlocked;
          out = EvaluateToJson(det, settings, artefacts, keep_curves);
        }
        return JsonToPython(out);
      },
      py::arg("detections"), py::arg("part"), py::arg("thresholds"), py::arg("calib_fraction"),
      py::arg("mca_variant"), py::arg("artefacts"), py::arg("keep_curves"));
}

}  // namespace calib::python
