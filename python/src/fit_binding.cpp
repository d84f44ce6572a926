// calib._calib.fit: `calib fit` on detections in memory. The keywords go to
// the settings table as they are (settings_binding.hpp) and the one builder
// of fit options (calib/fitters/fit_request.hpp) that `calib fit` uses turns
// them into the fit's options, so the same settings give the same artefact
// and the same bad value the same refusal; the tests hold both to that.
#include <pybind11/stl.h>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/fit_request.hpp"
#include "calib/split.hpp"
#include "detections_handle.hpp"
#include "options/flag_text.hpp"
#include "settings_binding.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

ArtefactInput InputOf(const DetectionsHandle& det, const FitRequest& r, size_t rows) {
  ArtefactInput in;
  in.path = det.path;
  in.sha256 = det.sha256;
  in.source = det.source;
  in.part = std::string(PartName(r.part));
  in.calib_fraction = r.calib_fraction;
  in.n_detections = static_cast<std::int64_t>(rows);
  return in;
}

std::shared_ptr<ArtefactHandle> Fit(const DetectionsHandle& det, const py::dict& settings) {
  const FitRequest r = MakeFitRequest(SettingInputsOf(settings), Spelling::kKeyword);
  auto out = std::make_shared<ArtefactHandle>();
  py::gil_scoped_release unlocked;
  const auto rows = app::SelectNonEmptyPart(det.d.sample, r.part, r.calib_fraction, "calib_fraction", det.Source());
  const ArtefactInput input = InputOf(det, r, rows.size());
  out->a = r.task == Task::kClassification ? FitClassificationArtefact(det.d, rows, r.classification, input)
                                           : FitRegressionArtefact(det.d, rows, r.regression, input);
  return out;
}

}  // namespace

void RegisterFit(py::module_& m) {
  m.def(
      "fit", [](const DetectionsHandle& det, const py::kwargs& settings) { return Fit(det, settings); },
      py::arg("detections"));
}

}  // namespace calib::python
