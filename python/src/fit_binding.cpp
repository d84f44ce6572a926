// calib._calib.fit: `calib fit` on detections in memory. The options are
// built from the keywords exactly as the command line builds them from its
// flags (apps/commands/fit.cpp), so that the same settings give the same
// artefact; the tests hold the two to the same bits.
#include <pybind11/stl.h>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/grid.hpp"
#include "calib/split.hpp"
#include "detections_handle.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

struct FitArguments {
  std::string task, method, scope, thresholds, fitter, objective, part, mca_variant;
  std::optional<double> gamma;
  std::uint64_t seed = 0;
  double calib_fraction = 0.4;
  int min_class_samples = 50;
  int hb_bins = 15;
  int threads = 0;
};

template <typename T>
T Require(std::optional<T> v, const std::string& flag, const std::string& text,
          const std::string& choices) {
  if (!v) ThrowUsage(flag + ": '" + text + "' is not one of " + choices);
  return *v;
}

Scope ParseScopeArgument(const std::string& text) {
  if (text == "global") return Scope::kGlobal;
  if (text == "classwise") return Scope::kClasswise;
  ThrowUsage("--scope: '" + text + "' must be global or classwise");
}

McaVariant ParseMcaVariant(const std::string& text) {
  if (text == "design") return McaVariant::kDesign;
  if (text == "uncertainty-toolbox") return McaVariant::kUncertaintyToolbox;
  ThrowUsage("--mca-variant: '" + text + "' must be design or uncertainty-toolbox");
}

template <typename Options>
void SetCommon(const FitArguments& f, Options* o) {
  o->scope = ParseScopeArgument(f.scope);
  o->thresholds = ParseThresholdGrid(f.thresholds, "--thresholds");
  o->fitter = Require(ParseFitter(f.fitter), "--fitter", f.fitter, "de, nlopt, ceres");
  o->seed = f.seed;
  o->min_class_samples = f.min_class_samples;
  o->de.threads = f.threads;
}

ArtefactInput InputOf(const DetectionsHandle& det, const FitArguments& f, Part part, size_t rows) {
  ArtefactInput in;
  in.path = det.path;
  in.sha256 = det.sha256;
  in.part = std::string(PartName(part));
  in.calib_fraction = f.calib_fraction;
  in.n_detections = static_cast<std::int64_t>(rows);
  return in;
}

std::shared_ptr<ArtefactHandle> Fit(const DetectionsHandle& det, const FitArguments& f) {
  if (!(f.calib_fraction >= 0.0 && f.calib_fraction <= 1.0))
    ThrowUsage("--calib-fraction must lie in [0, 1]");
  const Part part = ParsePart(f.part, "--part");
  auto out = std::make_shared<ArtefactHandle>();
  if (f.task == "reg") {
    RegressionFitOptions o;
    o.method = Require(ParseRegMethod(f.method), "--method", f.method, "Depth, TS, DA-TS (for --task reg)");
    SetCommon(f, &o);
    o.gamma = f.gamma.value_or(0.3);
    const std::string objective = f.objective.empty() ? "mca" : f.objective;
    if (objective == "mca") o.loss = VarianceLoss::kMca;
    else if (objective == "gaussian-nll") o.loss = VarianceLoss::kGaussianNll;
    else ThrowUsage("--objective: '" + objective + "' must be mca or gaussian-nll for --task reg");
    o.mca_variant = ParseMcaVariant(f.mca_variant);
    o.nlopt.max_evaluations = 20000;
    std::string why;
    if (!o.IsValid(&why)) ThrowUsage(why);
    py::gil_scoped_release unlocked;
    const auto rows = SelectPart(det.d.sample, part, f.calib_fraction);
    out->a = FitRegressionArtefact(det.d, rows, o, InputOf(det, f, part, rows.size()));
    return out;
  }
  if (f.task != "cls") ThrowUsage("--task: '" + f.task + "' must be cls or reg");
  ClassificationFitOptions o;
  o.method = Require(ParseClsMethod(f.method), "--method", f.method,
                     "TS, PS, IR, HB, DA-TS, DA-PS, DA-IR (for --task cls)");
  SetCommon(f, &o);
  o.gamma = f.gamma.value_or(0.2);
  const std::string objective = f.objective.empty() ? "nll" : f.objective;
  if (objective == "nll") o.loss = ConfidenceLoss::kNll;
  else if (objective == "brier") o.loss = ConfidenceLoss::kBrier;
  else ThrowUsage("--objective: '" + objective + "' must be nll or brier for --task cls");
  o.hb_bins = f.hb_bins;
  // The command line's default budget (smaller for DA-IR, whose objective
  // never meets NLopt's ftol).
  o.nlopt.max_evaluations = o.method == ClsMethod::kDAIR ? 2000 : 20000;
  std::string why;
  if (!o.IsValid(&why)) ThrowUsage(why);
  py::gil_scoped_release unlocked;
  const auto rows = SelectPart(det.d.sample, part, f.calib_fraction);
  out->a = FitClassificationArtefact(det.d, rows, o, InputOf(det, f, part, rows.size()));
  return out;
}

}  // namespace

void RegisterFit(py::module_& m) {
  m.def(
      "fit",
      [](const DetectionsHandle& det, std::string task, std::string method, std::string scope,
         std::string thresholds, std::optional<double> gamma, std::string fitter,
         std::string objective, std::uint64_t seed, std::string part, double calib_fraction,
         int min_class_samples, int hb_bins, std::string mca_variant, int threads) {
        FitArguments f{std::move(task),   std::move(method),     std::move(scope),
                       std::move(thresholds), std::move(fitter), std::move(objective),
                       std::move(part),   std::move(mca_variant), gamma,
                       seed,              calib_fraction,        min_class_samples,
                       hb_bins,           threads};
        return Fit(det, f);
      },
      py::arg("detections"), py::arg("task"), py::arg("method"), py::arg("scope"),
      py::arg("thresholds"), py::arg("gamma"), py::arg("fitter"), py::arg("objective"),
      py::arg("seed"), py::arg("part"), py::arg("calib_fraction"), py::arg("min_class_samples"),
      py::arg("hb_bins"), py::arg("mca_variant"), py::arg("threads"));
}

}  // namespace calib::python
