// calib._calib.Artefact: an artefact from and to its JSON document and
// files, and applied to detections (what `calib apply` computes).
#include <pybind11/stl.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/export_onnx.hpp"
#include "calib/io/sha256.hpp"
#include "detections_handle.hpp"
#include "errors.hpp"
#include "json_convert.hpp"
#include "numpy_views.hpp"

namespace py = pybind11;

namespace calib::python {
namespace {

using Handle = std::shared_ptr<ArtefactHandle>;

Handle FromDocument(py::handle doc, const std::string& source) {
  const nlohmann::json j = PythonToJson(doc, source);
  auto h = std::make_shared<ArtefactHandle>();
  try {
    h->a = io::ArtefactFromJson(j, source);
  } catch (const nlohmann::json::exception& e) {
    // As io::ReadArtefact words it for a file.
    ThrowInvalidData(source + ": malformed artefact (" + e.what() + ")");
  }
  return h;
}

Handle Read(const std::string& path) {
  auto h = std::make_shared<ArtefactHandle>();
  py::gil_scoped_release unlocked;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw MissingFile(path + ": cannot open the artefact (does it exist?)");
  }
  h->a = io::ReadArtefact(path);
  return h;
}

// `calib apply`'s rule and words: only a threshold of the artefact's grid.
const ThresholdFit& FitAtOrThrow(const Artefact& a, double threshold, const std::string& name) {
  const ThresholdFit* fit = a.FitAt(threshold);
  if (fit) return *fit;
  std::ostringstream grid;
  for (size_t k = 0; k < a.fits.size(); ++k) grid << (k ? "," : "") << a.fits[k].threshold;
  std::ostringstream msg;
  msg << "threshold " << threshold << ": " << name << " has no fit at that threshold; its grid is "
      << grid.str();
  ThrowUsage(msg.str());
}

py::array Apply(const ArtefactHandle& h, const DetectionsHandle& det, double threshold,
                const std::string& name) {
  const ThresholdFit& fit = FitAtOrThrow(h.a, threshold, name);
  std::vector<Eigen::Index> rows(static_cast<size_t>(det.d.size()));
  for (Eigen::Index i = 0; i < det.d.size(); ++i) rows[static_cast<size_t>(i)] = i;
  if (h.a.task() == Task::kClassification) {
    Eigen::ArrayXd score;
    {
      py::gil_scoped_release unlocked;
      score = CalibratedConfidences(h.a, fit, det.d, rows, det.Source());
    }
    return TakeOver(std::move(score));
  }
  BoxArray var;
  {
    py::gil_scoped_release unlocked;
    var = CalibratedVariances(h.a, fit, det.d, rows, det.Source());
  }
  return TakeOver(std::move(var));
}

// `calib export --format onnx`: the fit at `threshold` (or the only one)
// as an ONNX model at `path`, standalone or grafted onto `append_to`'s model.
void WriteOnnx(const ArtefactHandle& h, const std::string& path, std::optional<double> threshold,
               const std::string& precision, const std::optional<std::string>& append_to,
               const std::map<std::string, std::string>& connect, const std::string& name) {
  const ThresholdFit* fit = nullptr;
  if (threshold) {
    fit = &FitAtOrThrow(h.a, *threshold, name);
  } else if (h.a.fits.size() == 1) {
    fit = &h.a.fits.front();
  } else {
    ThrowUsage("threshold: an ONNX model holds one fit and " + name + " has " +
               std::to_string(h.a.fits.size()) + "; give threshold= one of " + [&] {
                 std::ostringstream grid;
                 for (size_t k = 0; k < h.a.fits.size(); ++k) grid << (k ? "," : "") << h.a.fits[k].threshold;
                 return grid.str();
               }());
  }
  io::OnnxOptions options;
  if (precision == "float64") options.precision = io::OnnxPrecision::kFloat64;
  else if (precision != "float32")
    ThrowUsage("precision '" + precision + "': expected float32 (TensorRT and onnxruntime) or float64 (onnxruntime)");
  if (!append_to && !connect.empty())
    ThrowUsage("connect: feeds the calibrator from a model's tensors; give the model as append_to");
  if (append_to && connect.empty())
    ThrowUsage("append_to " + *append_to + ": say which tensors feed the calibrator with connect={input: tensor}");
  py::gil_scoped_release unlocked;
  // The digest of the artefact as save() writes it (what `calib fit` wrote).
  const io::ExportSource source{name, io::Sha256Hex(io::ArtefactToJson(h.a).dump(1) + "\n")};
  std::string bytes;
  if (!append_to) {
    bytes = io::OnnxModelExport(h.a, *fit, source, options);
  } else {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(*append_to, ec))
      throw MissingFile(*append_to + ": not a regular file (does it exist?); give the detector's .onnx file");
    std::ifstream in(*append_to, std::ios::binary);
    std::ostringstream model;
    model << in.rdbuf();
    std::vector<io::OnnxConnection> connections;
    for (const auto& [input, tensor] : connect) connections.push_back({input, tensor});
    bytes = io::OnnxAppendExport(model.str(), *append_to, connections, h.a, *fit, source, options);
  }
  io::WriteTextAtomically(path, bytes);
}

}  // namespace

void RegisterArtefact(py::module_& m) {
  py::class_<ArtefactHandle, Handle>(m, "Artefact", "A fitted artefact (see calib.Artefact)")
      .def_static("from_document", &FromDocument, py::arg("document"), py::arg("source"))
      .def_static("read", &Read, py::arg("path"))
      .def("document", [](const ArtefactHandle& h) { return JsonToPython(io::ArtefactToJson(h.a)); })
      .def("write",
           [](const ArtefactHandle& h, const std::string& path) {
             py::gil_scoped_release unlocked;
             io::WriteArtefact(path, h.a);
           },
           py::arg("path"))
      .def("apply", &Apply, py::arg("detections"), py::arg("threshold"), py::arg("name"))
      .def("write_onnx", &WriteOnnx, py::arg("path"), py::arg("threshold"), py::arg("precision"),
           py::arg("append_to"), py::arg("connect"), py::arg("name"))
      .def_property_readonly("task", [](const ArtefactHandle& h) { return std::string(TaskName(h.a.task())); })
      .def_property_readonly("thresholds", [](const ArtefactHandle& h) {
        std::vector<double> grid;
        for (const auto& f : h.a.fits) grid.push_back(f.threshold);
        return grid;
      });
}

}  // namespace calib::python
