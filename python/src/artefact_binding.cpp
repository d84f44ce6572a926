// calib._calib.Artefact: an artefact from and to its JSON document and
// files, and applied to detections (what `calib apply` computes).
#include <pybind11/stl.h>

#include <filesystem>
#include <sstream>

#include "artefact_handle.hpp"
#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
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
      .def_property_readonly("task", [](const ArtefactHandle& h) { return std::string(TaskName(h.a.task())); })
      .def_property_readonly("thresholds", [](const ArtefactHandle& h) {
        std::vector<double> grid;
        for (const auto& f : h.a.fits) grid.push_back(f.threshold);
        return grid;
      });
}

}  // namespace calib::python
