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
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"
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
  // The other method-setting flags given (--bounds, --de-*, --nlopt-*,
  // --da-ir-search), each as the command line's flag and its text.
  std::vector<std::pair<std::string, std::string>> flags;
};

// The command line's flags, as calib fit takes them: one builder of fit
// options (apps/options/fit_options.hpp) serves the CLI, sweep and Python.
// The keywords of `flags` are parsed by the command line's own flag
// definitions (so their ranges and messages are the CLI's), and `given`
// records them, so that one the method or fitter does not use is refused
// as `calib fit` refuses it.
app::MethodSettingFlags SettingsOf(const FitArguments& f, CLI::App* given) {
  app::MethodSettingFlags settings;
  app::RegisterMethodSettingFlags(*given, &settings);
  settings.fitter = f.fitter;
  settings.objective = f.objective;
  settings.mca_variant = f.mca_variant;
  settings.seed = f.seed;
  settings.min_class_samples = f.min_class_samples;
  settings.hb_bins = f.hb_bins;
  settings.threads = f.threads;
  // CLI11 parses its arguments from the last.
  std::vector<std::string> argv;
  for (auto it = f.flags.rbegin(); it != f.flags.rend(); ++it) {
    argv.push_back(it->second);
    argv.push_back(it->first);
  }
  try {
    given->parse(argv);
  } catch (const CLI::ParseError& e) {
    ThrowUsage(e.what());
  }
  return settings;
}

template <typename Method>
app::FitTarget<Method> TargetOf(const FitArguments& f, Method method, double default_gamma) {
  app::FitTarget<Method> t;
  t.method = method;
  t.scope = app::ParseScope(f.scope, "--scope");
  t.gamma = f.gamma.value_or(default_gamma);
  t.thresholds = ParseThresholdGrid(f.thresholds, "--thresholds");
  t.fitter = app::ParseFitter(f.fitter, "--fitter");
  return t;
}

ArtefactInput InputOf(const DetectionsHandle& det, const FitArguments& f, Part part, size_t rows) {
  ArtefactInput in;
  in.path = det.path;
  in.sha256 = det.sha256;
  in.source = det.source;
  in.part = std::string(PartName(part));
  in.calib_fraction = f.calib_fraction;
  in.n_detections = static_cast<std::int64_t>(rows);
  return in;
}

std::shared_ptr<ArtefactHandle> Fit(const DetectionsHandle& det, const FitArguments& f) {
  app::CheckRealIn(f.calib_fraction, "calib_fraction", 0.0, true, 1.0, true);
  const Part part = ParsePart(f.part, "--part");
  auto out = std::make_shared<ArtefactHandle>();
  CLI::App given;
  if (f.task == "reg") {
    const RegressionFitOptions o = app::MakeRegressionFitOptions(
        SettingsOf(f, &given),
        TargetOf(f, app::ParseRegMethodFlag(f.method, "--method (--task reg)"), app::kDefaultRegGamma),
        &given);
    py::gil_scoped_release unlocked;
    const auto rows = app::SelectNonEmptyPart(det.d.sample, part, f.calib_fraction, "calib_fraction", det.Source());
    out->a = FitRegressionArtefact(det.d, rows, o, InputOf(det, f, part, rows.size()));
    return out;
  }
  if (f.task != "cls") ThrowUsage("--task: '" + f.task + "' must be cls or reg");
  const ClassificationFitOptions o = app::MakeClassificationFitOptions(
      SettingsOf(f, &given),
      TargetOf(f, app::ParseClsMethodFlag(f.method, "--method (--task cls)"), app::kDefaultClsGamma),
      &given);
  py::gil_scoped_release unlocked;
  const auto rows = app::SelectNonEmptyPart(det.d.sample, part, f.calib_fraction, "calib_fraction", det.Source());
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
         int min_class_samples, int hb_bins, std::string mca_variant, int threads,
         std::vector<std::pair<std::string, std::string>> flags) {
        FitArguments f{std::move(task),   std::move(method),     std::move(scope),
                       std::move(thresholds), std::move(fitter), std::move(objective),
                       std::move(part),   std::move(mca_variant), gamma,
                       seed,              calib_fraction,        min_class_samples,
                       hb_bins,           threads,               std::move(flags)};
        return Fit(det, f);
      },
      py::arg("detections"), py::arg("task"), py::arg("method"), py::arg("scope"),
      py::arg("thresholds"), py::arg("gamma"), py::arg("fitter"), py::arg("objective"),
      py::arg("seed"), py::arg("part"), py::arg("calib_fraction"), py::arg("min_class_samples"),
      py::arg("hb_bins"), py::arg("mca_variant"), py::arg("threads"), py::arg("flags"));
}

}  // namespace calib::python
