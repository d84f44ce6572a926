// The estimators' calls into the library (DESIGN section 10): one calibrator
// fitted on exactly the arrays given, and applied to arrays, without a
// detections file or its Python stand-in. The settings pass through the
// settings table (a constructor parameter left at its default is no request
// to use the setting; one set otherwise is judged as calib.fit judges it);
// the fit is `calib fit --part all --thresholds 0` on those rows (every row
// has sigmoid(logit) >= 0), so the artefact is an ordinary one, to the bit.
//
// The arrays are laid into the library's detections columns the fit and the
// maps read; the columns of the data model they do not read hold what the
// estimator's contract says: one frame (sample 0) with no centre distance
// (0), and for VarianceCalibrator.fit true positives (matched 1, logit 0:
// a threshold of 0 keeps every row). The reader's rules then check the
// columns given, naming the argument and the row.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "array_input.hpp"
#include "artefact_handle.hpp"
#include "calib/artefact.hpp"
#include "calib/error.hpp"
#include "calib/fitters/fit_request.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "numpy_views.hpp"
#include "python_values.hpp"
#include "settings_binding.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

using Optional = std::optional<DoubleIn>;

// The estimator's settings: its constructor parameters (those not at their
// default), its `search` dict (every key a search setting), and the rows-as-
// given fit: task, threshold 0, part all.
FitSettingInputs EstimatorSettings(Task task, const py::dict& params, py::handle search, const std::string& owner) {
  FitSettingInputs in;
  for (auto [key, value] : params) {
    const FitSetting& s = FitSettingNamed(key.cast<std::string>());
    const SettingInput input = SettingInputOf(s, value);
    if (s.group == SettingGroup::kTarget || !IsDefaultSetting(s, CheckedSetting(s, input, Spelling::kKeyword), task))
      in.Give(s.name, input);
  }
  if (!search.is_none()) {
    if (!PyDict_Check(search.ptr()))
      ThrowUsage(owner + ": search must be None or a dict of search settings; got " + TypeName(search));
    std::string keys;
    for (const FitSetting& s : FitSettingTable())
      if (s.group == SettingGroup::kSearch) keys += (keys.empty() ? "" : ", ") + SettingLabel(s, Spelling::kKeyword);
    for (auto [key, value] : py::reinterpret_borrow<py::dict>(search)) {
      const std::string name = PyUnicode_Check(key.ptr()) ? key.cast<std::string>() : std::string();
      const FitSetting* s = FindFitSetting(name);
      if (s == nullptr || s->group != SettingGroup::kSearch || name.find('-') != std::string::npos)
        ThrowUsage(owner + ": search has " + Shown(key) + "; its keys are " + keys);
      if (!value.is_none()) in.Give(s->name, SettingInputOf(*s, value));
    }
  }
  in.Give("task", SettingInput::Text(task == Task::kClassification ? "cls" : "reg"));
  in.Give("thresholds", SettingInput::Text("0"));
  in.Give("part", SettingInput::Text("all"));
  return in;
}

// One frame, no centre distance, labels and classes as given.
Detections Rows(py::ssize_t n, const Int32In& label, py::handle class_names, const std::string& owner) {
  Detections d;
  d.class_names = ClassNamesOf(class_names, owner + ": argument 'class_names'");
  d.sample = Int64Array::Zero(n);
  d.center_dist = Eigen::ArrayXd::Zero(n);
  d.label = CopyVector<Eigen::ArrayXi>(label);
  return d;
}

ArtefactInput InputOf(const FitRequest& r, Eigen::Index n) {
  ArtefactInput in;
  in.part = std::string(PartName(r.part));
  in.calib_fraction = r.calib_fraction;
  in.n_detections = static_cast<std::int64_t>(n);
  return in;
}

std::vector<Eigen::Index> AllRows(Eigen::Index n) {
  std::vector<Eigen::Index> rows(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) rows[static_cast<size_t>(i)] = i;
  return rows;
}

// The fit of every row of `d`, its arrays checked first (without the GIL).
template <typename FitArtefact>
std::shared_ptr<ArtefactHandle> FitEveryRow(const Detections& d, const FitRequest& r, const std::string& owner,
                                            const FitArtefact& fit) {
  auto out = std::make_shared<ArtefactHandle>();
  py::gil_scoped_release unlocked;
  CheckArrays(d, owner);
  out->a = fit(AllRows(d.size()), InputOf(r, d.size()));
  return out;
}

std::shared_ptr<ArtefactHandle> FitConfidence(const DoubleIn& logit, const ByteIn& matched, const Int32In& label,
                                              const Optional& density, const Optional& z_dens,
                                              py::handle class_names, const py::dict& params, py::handle search,
                                              const std::string& owner) {
  const FitRequest r = MakeFitRequest(EstimatorSettings(Task::kClassification, params, search, owner), Spelling::kKeyword);
  Detections d = Rows(logit.shape(0), label, class_names, owner);
  d.logit = CopyVector<Eigen::ArrayXd>(logit);
  d.matched = CopyVector<ByteArray>(matched);
  d.density = OptionalVector(density);
  d.z_dens = OptionalVector(z_dens);
  return FitEveryRow(d, r, owner, [&](const auto& rows, const ArtefactInput& input) {
    return FitClassificationArtefact(d, rows, r.classification, input);
  });
}

std::shared_ptr<ArtefactHandle> FitVariance(const DoubleIn& mean, const DoubleIn& var, const DoubleIn& gt,
                                            const Int32In& label, const Optional& density, const Optional& ego_dist,
                                            const Optional& z_dens, py::handle class_names, const py::dict& params,
                                            py::handle search, const std::string& owner) {
  const FitRequest r = MakeFitRequest(EstimatorSettings(Task::kRegression, params, search, owner), Spelling::kKeyword);
  const py::ssize_t n = var.shape(0);
  Detections d = Rows(n, label, class_names, owner);
  d.logit = Eigen::ArrayXd::Zero(n);
  d.matched = ByteArray::Ones(n);
  d.mean = CopyBoxes(mean);
  d.var = CopyBoxes(var);
  d.gt = CopyBoxes(gt);
  d.density = OptionalVector(density);
  d.ego_dist = OptionalVector(ego_dist);
  d.z_dens = OptionalVector(z_dens);
  return FitEveryRow(d, r, owner, [&](const auto& rows, const ArtefactInput& input) {
    return FitRegressionArtefact(d, rows, r.regression, input);
  });
}

const ThresholdFit& FitAtZero(const Artefact& a) {
  const ThresholdFit* fit = a.FitAt(0.0);
  if (fit == nullptr) ThrowUsage("the estimator's artefact has no fit at threshold 0; fit the estimator again");
  return *fit;
}

py::array ApplyConfidence(const ArtefactHandle& h, const DoubleIn& logit, const Int32In& label,
                          const Optional& density, const Optional& z_dens, const std::string& owner) {
  const py::ssize_t n = logit.shape(0);
  Detections d = Rows(n, label, py::cast(h.a.class_names), owner);
  d.logit = CopyVector<Eigen::ArrayXd>(logit);
  d.matched = ByteArray::Zero(n);
  d.density = OptionalVector(density);
  d.z_dens = OptionalVector(z_dens);
  Eigen::ArrayXd score;
  {
    py::gil_scoped_release unlocked;
    CheckArrays(d, owner);
    score = CalibratedConfidences(h.a, FitAtZero(h.a), d, AllRows(d.size()), owner);
  }
  return TakeOver(std::move(score));
}

py::array ApplyVariance(const ArtefactHandle& h, const DoubleIn& var, const Int32In& label, const Optional& density,
                        const Optional& ego_dist, const Optional& z_dens, const std::string& owner) {
  const py::ssize_t n = var.shape(0);
  Detections d = Rows(n, label, py::cast(h.a.class_names), owner);
  d.logit = Eigen::ArrayXd::Zero(n);
  d.matched = ByteArray::Zero(n);
  d.var = CopyBoxes(var);
  d.density = OptionalVector(density);
  d.ego_dist = OptionalVector(ego_dist);
  d.z_dens = OptionalVector(z_dens);
  BoxArray out;
  {
    py::gil_scoped_release unlocked;
    CheckArrays(d, owner);
    out = CalibratedVariances(h.a, FitAtZero(h.a), d, AllRows(d.size()), owner);
  }
  return TakeOver(std::move(out));
}

}  // namespace

void RegisterEstimators(py::module_& m) {
  m.def("fit_confidence", &FitConfidence, py::arg("logit"), py::arg("matched"), py::arg("label"),
        py::arg("density"), py::arg("z_dens"), py::arg("class_names"), py::arg("params"), py::arg("search"),
        py::arg("owner"));
  m.def("fit_variance", &FitVariance, py::arg("mean"), py::arg("var"), py::arg("gt"), py::arg("label"),
        py::arg("density"), py::arg("ego_dist"), py::arg("z_dens"), py::arg("class_names"), py::arg("params"),
        py::arg("search"), py::arg("owner"));
  m.def("apply_confidence", &ApplyConfidence, py::arg("artefact"), py::arg("logit"), py::arg("label"),
        py::arg("density"), py::arg("z_dens"), py::arg("owner"));
  m.def("apply_variance", &ApplyVariance, py::arg("artefact"), py::arg("var"), py::arg("label"),
        py::arg("density"), py::arg("ego_dist"), py::arg("z_dens"), py::arg("owner"));
}

}  // namespace calib::python
