// calib._calib's density functions: the query-density model of DESIGN
// section 13 fitted on numpy arrays, scored, saved and loaded (what
// `calib density fit` and `score` compute). The features arrive as C-ordered
// float32 or float64 [N, D] arrays, read in place.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <memory>

#include "calib/density/model.hpp"
#include "calib/error.hpp"
#include "calib/io/density_model_file.hpp"
#include "errors.hpp"
#include "density_binding.hpp"
#include "numpy_views.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

using ModelHandle = std::shared_ptr<density::DensityModel>;

// A view of `features` (the Python layer made it C-ordered float32 or
// float64, two-dimensional); `keep` holds the array while it is read.
density::FeatureView ViewOf(const py::array& features) {
  if (features.ndim() != 2) ThrowInvalidData("features must be two-dimensional, [N, D]");
  const auto rows = static_cast<Eigen::Index>(features.shape(0)), cols = static_cast<Eigen::Index>(features.shape(1));
  if (py::isinstance<py::array_t<float>>(features)) {
    return density::FeatureView(static_cast<const float*>(features.data()), rows, cols);
  }
  return density::FeatureView(static_cast<const double*>(features.data()), rows, cols);
}

std::vector<int> LabelsOf(const py::array_t<int, py::array::c_style | py::array::forcecast>& label) {
  return std::vector<int>(label.data(), label.data() + label.size());
}

ModelHandle Fit(const py::array& features, const py::array_t<int, py::array::c_style | py::array::forcecast>& label,
                const std::string& estimator, std::uint64_t seed,
                const std::vector<std::pair<std::string, std::string>>& settings,
                const std::vector<std::string>& class_names) {
  density::DensityFitRequest request;
  request.estimator = density::FindEstimator(estimator);
  if (!request.estimator) {
    ThrowUsage("estimator: '" + estimator + "' is unknown; use one of " + density::EstimatorNames());
  }
  request.settings = density::DefaultSettings(*request.estimator);
  for (const auto& [name, text] : settings) {
    if (!request.settings.Has(name)) {
      ThrowUsage(name + ": estimator '" + estimator + "' has no such setting");
    }
    request.settings.Set(name, text, name);
  }
  request.seed = seed;
  request.class_names = class_names;
  request.source = {"features", "label"};
  const density::FeatureView x = ViewOf(features);
  const std::vector<int> labels = LabelsOf(label);
  py::gil_scoped_release unlocked;
  return std::make_shared<density::DensityModel>(density::FitDensityModel(x, labels, request));
}

py::array ScoreSamples(const ModelHandle& m, const py::array& features) {
  const density::FeatureView x = ViewOf(features);
  Eigen::ArrayXd out;
  {
    py::gil_scoped_release unlocked;
    density::CheckScorable(*m, x, {"features", "label"});
    out = density::MarginalLogDensity(*m, x).array();
  }
  return TakeOver(std::move(out));
}

py::array ClassLogDensities(const ModelHandle& m, const py::array& features) {
  const density::FeatureView x = ViewOf(features);
  auto out = std::make_unique<density::RowMatrixXd>();
  {
    py::gil_scoped_release unlocked;
    density::CheckScorable(*m, x, {"features", "label"});
    *out = density::ClassLogDensities(*m, x);
  }
  density::RowMatrixXd* raw = out.get();
  py::capsule owner(out.release(), [](void* p) { delete static_cast<density::RowMatrixXd*>(p); });
  const auto s = static_cast<py::ssize_t>(sizeof(double));
  return py::array(py::dtype::of<double>(), {raw->rows(), raw->cols()}, {s * raw->cols(), s}, raw->data(), owner);
}

py::array Normalized(const ModelHandle& m, const py::array& features,
                     const py::array_t<int, py::array::c_style | py::array::forcecast>& label) {
  const density::FeatureView x = ViewOf(features);
  const std::vector<int> labels = LabelsOf(label);
  Eigen::ArrayXd out;
  {
    py::gil_scoped_release unlocked;
    out = density::NormalizedDensity(*m, x, labels, {"features", "label"}).array();
  }
  return TakeOver(std::move(out));
}

void Save(const ModelHandle& m, const std::string& path) {
  py::gil_scoped_release unlocked;
  io::WriteDensityModel(path, *m);
}

ModelHandle Load(const std::string& path) {
  py::gil_scoped_release unlocked;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw MissingFile(path + ": cannot open the density model (does it exist?)");
  }
  return std::make_shared<density::DensityModel>(io::ReadDensityModel(path));
}

py::dict Notes(const std::vector<density::FitNote>& notes) {
  py::dict d;
  for (const auto& n : notes) d[py::str(n.name)] = n.value;
  return d;
}

// What the model holds besides its parameters, as plain Python values.
py::dict Describe(const ModelHandle& m) {
  py::dict d;
  d["estimator"] = std::string(m->estimator->name);
  d["seed"] = m->seed;
  d["dims"] = m->dims;
  d["class_names"] = m->class_names;
  py::dict settings;
  for (const density::SettingSpec* spec : m->settings.specs()) {
    const std::string name(spec->name);
    if (spec->kind == density::SettingKind::kChoice) settings[py::str(name)] = m->settings.Choice(name);
    else if (spec->kind == density::SettingKind::kInteger) settings[py::str(name)] = m->settings.Integer(name);
    else settings[py::str(name)] = m->settings.Real(name);
  }
  d["settings"] = settings;
  py::list classes;
  for (const density::ClassModel& c : m->classes) {
    py::dict cd;
    cd["samples"] = c.samples;
    cd["fallback"] = c.fallback ? "pooled" : "";
    cd["log_prior"] = c.log_prior;
    cd["quantiles"] = py::make_tuple(c.quantiles.lo, c.quantiles.hi);
    cd["notes"] = Notes(c.notes);
    classes.append(cd);
  }
  d["classes"] = classes;
  d["input"] = py::make_tuple(m->input.path, m->input.sha256, m->input.rows);
  return d;
}

py::list EstimatorSettings() {
  py::list out;
  for (const density::EstimatorDefinition* e : density::Estimators()) {
    py::list names;
    const density::Settings defaults = density::DefaultSettings(*e);
    for (const density::SettingSpec* s : defaults.specs()) names.append(std::string(s->name));
    out.append(py::make_tuple(std::string(e->name), names));
  }
  return out;
}

}  // namespace

void RegisterDensity(py::module_& m) {
  py::class_<density::DensityModel, ModelHandle>(m, "_DensityModel");
  m.def("density_fit", &Fit);
  m.def("density_score_samples", &ScoreSamples);
  m.def("density_class_log_densities", &ClassLogDensities);
  m.def("density_normalized", &Normalized);
  m.def("density_save", &Save);
  m.def("density_load", &Load);
  m.def("density_describe", &Describe);
  m.def("density_estimators", &EstimatorSettings);
}

}  // namespace calib::python
