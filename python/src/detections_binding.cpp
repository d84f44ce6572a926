// calib._calib.Detections: reading a detections file, building detections
// from numpy arrays with the reader's validation, and numpy views of them.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "array_input.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/predictions_file.hpp"
#include "detections_handle.hpp"
#include "errors.hpp"
#include "numpy_views.hpp"
#include "python_values.hpp"

namespace py = pybind11;

namespace calib::python {
io::DetectionsSource PythonSource(const std::string& data, const std::string& data_arg,
                                  const std::string& ground_truth, const std::string& query) {
  for (const std::string& partner : {ground_truth, query}) {
    std::error_code ec;
    if (!partner.empty() && !std::filesystem::is_regular_file(partner, ec)) throw MissingFile(partner + ": no such file");
  }
  io::DetectionsSource source;
  source.data = data;
  source.ground_truth = ground_truth;
  source.query = query;
  source.data_flag = data_arg;
  source.ground_truth_flag = "ground_truth";
  source.query_flag = "query";
  return source;
}

namespace {

// Through the one loader (io/detections_source.hpp): a detections file, or
// raw predictions (with `ground_truth`, `query`) matched on the fly.
std::shared_ptr<DetectionsHandle> Read(const std::string& path, const std::string& ground_truth,
                                       const std::string& query) {
  auto h = std::make_shared<DetectionsHandle>();
  h->path = path;
  {
    py::gil_scoped_release unlocked;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      // The reader's words, raised as the OSError a missing file is in Python.
      throw MissingFile(path + ": cannot open as an HDF5 file (does it exist, and is it a "
                               "detections file written with h5py or HDF5?)");
    }
    const io::DetectionsSource source = PythonSource(path, "path", ground_truth, query);
    const io::SourceForm form = io::FormOf(source);
    io::DetectionsRequest request;
    request.hash = request.truth = true;
    request.query = form != io::SourceForm::kDetectionsFile;
    io::LoadedDetections loaded = io::LoadDetections(source, form, request);
    h->d = std::move(loaded.detections);
    h->sha256 = std::move(loaded.sha256);
    h->truth = std::move(loaded.truth);
    h->query = std::move(loaded.query);
    const nlohmann::json record = io::SourceRecord(loaded, request.match);
    if (!record.is_null()) h->source = record.dump();
  }
  return h;
}

std::shared_ptr<DetectionsHandle> FromArrays(
    py::handle class_names, const Int64In& sample, const Int32In& label,
    const DoubleIn& logit, const ByteIn& matched, const DoubleIn& center_dist,
    const std::optional<DoubleIn>& ego_dist, const std::optional<DoubleIn>& density,
    const std::optional<DoubleIn>& z_dens, const std::optional<DoubleIn>& mean,
    const std::optional<DoubleIn>& var, const std::optional<DoubleIn>& gt,
    const std::optional<DoubleIn>& score_calibrated, const std::optional<DoubleIn>& var_calibrated,
    py::handle split, py::handle corruption, py::handle severity) {
  auto h = std::make_shared<DetectionsHandle>();
  Detections& d = h->d;
  // The attributes as the reader checks them (a str that is not UTF-8, a
  // bool for the severity, None for the class names: ValueError).
  d.class_names = ClassNamesOf(class_names, "Detections: argument 'class_names'");
  d.split = Utf8Text(split, "Detections: argument 'split'");
  d.corruption = Utf8Text(corruption, "Detections: argument 'corruption'");
  d.severity = OptionalInteger(severity, "Detections: argument 'severity'");
  d.sample = CopyVector<Int64Array>(sample);
  d.label = CopyVector<Eigen::ArrayXi>(label);
  d.logit = CopyVector<Eigen::ArrayXd>(logit);
  d.matched = CopyVector<ByteArray>(matched);
  d.center_dist = CopyVector<Eigen::ArrayXd>(center_dist);
  d.ego_dist = OptionalVector(ego_dist);
  d.density = OptionalVector(density);
  d.z_dens = OptionalVector(z_dens);
  d.score_calibrated = OptionalVector(score_calibrated);
  d.mean = OptionalBoxes(mean);
  d.var = OptionalBoxes(var);
  d.gt = OptionalBoxes(gt);
  d.var_calibrated = OptionalBoxes(var_calibrated);
  py::gil_scoped_release unlocked;
  CheckArrays(d, "Detections");
  return h;
}

template <typename EigenArray>
py::object ViewOf(const EigenArray& a, py::handle owner) {
  return ReadOnlyView(a, owner);
}
template <typename EigenArray>
py::object ViewOf(const std::optional<EigenArray>& a, py::handle owner) {
  if (!a) return py::none();
  return ReadOnlyView(*a, owner);
}

// A dataset of the detections as a read-only view that keeps `self` alive.
template <auto Member>
py::object FieldView(py::object self) {
  return ViewOf(self.cast<const DetectionsHandle&>().d.*Member, self);
}

}  // namespace

void RegisterDetections(py::module_& m) {
  using H = DetectionsHandle;
  py::class_<H, std::shared_ptr<H>>(m, "Detections",
                                    "Validated detections of one split (see calib.Detections)")
      .def_static("read", &Read, py::arg("path"), py::arg("ground_truth") = "", py::arg("query") = "")
      .def_static("from_arrays", &FromArrays, py::arg("class_names"), py::arg("sample"),
                  py::arg("label"), py::arg("logit"), py::arg("matched"), py::arg("center_dist"),
                  py::arg("ego_dist"), py::arg("density"), py::arg("z_dens"), py::arg("mean"),
                  py::arg("var"), py::arg("gt"), py::arg("score_calibrated"),
                  py::arg("var_calibrated"), py::arg("split"), py::arg("corruption"),
                  py::arg("severity"))
      .def("write",
           [](const H& h, const std::string& path, bool float32) {
             io::WriteOptions options;
             options.floats = float32 ? io::FloatStorage::kFloat32 : io::FloatStorage::kFloat64;
             py::gil_scoped_release unlocked;
             if (h.truth) {
               io::WriteMatchedDetections(path, MatchedDetections{h.d, *h.truth, h.query}, options);
             } else {
               io::WriteDetections(path, h.d, options);
             }
           },
           py::arg("path"), py::arg("float32"))
      .def_property_readonly("path", [](const H& h) -> py::object {
        if (h.path.empty()) return py::none();
        return py::str(h.path);
      })
      .def_property_readonly("sha256", [](const H& h) { return h.sha256; })
      .def_property_readonly("size", [](const H& h) { return h.d.size(); })
      .def_property_readonly("class_names", [](const H& h) { return h.d.class_names; })
      .def_property_readonly("split", [](const H& h) { return h.d.split; })
      .def_property_readonly("corruption", [](const H& h) { return h.d.corruption; })
      .def_property_readonly("severity", [](const H& h) { return h.d.severity; })
      .def_property_readonly("sample", &FieldView<&Detections::sample>)
      .def_property_readonly("label", &FieldView<&Detections::label>)
      .def_property_readonly("logit", &FieldView<&Detections::logit>)
      .def_property_readonly("matched", &FieldView<&Detections::matched>)
      .def_property_readonly("center_dist", &FieldView<&Detections::center_dist>)
      .def_property_readonly("ego_dist", &FieldView<&Detections::ego_dist>)
      .def_property_readonly("density", &FieldView<&Detections::density>)
      .def_property_readonly("z_dens", &FieldView<&Detections::z_dens>)
      .def_property_readonly("mean", &FieldView<&Detections::mean>)
      .def_property_readonly("var", &FieldView<&Detections::var>)
      .def_property_readonly("gt", &FieldView<&Detections::gt>)
      .def_property_readonly("score_calibrated", &FieldView<&Detections::score_calibrated>)
      .def_property_readonly("var_calibrated", &FieldView<&Detections::var_calibrated>)
      .def_property_readonly("prediction_index", &FieldView<&Detections::prediction_index>)
      .def_property_readonly("has_ground_truth", [](const H& h) { return h.truth.has_value(); });
}

}  // namespace calib::python
