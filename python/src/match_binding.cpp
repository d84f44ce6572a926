// calib._calib.match: `calib match` in memory (DESIGN section 11): raw
// predictions and ground truth, in either form, to validated Detections that
// keep the ground truth for detection quality.
#include <pybind11/stl.h>

#include "calib/error.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/raw_input.hpp"
#include "detections_handle.hpp"
#include "errors.hpp"

namespace py = pybind11;

namespace calib::python {

void RegisterMatch(py::module_& m) {
  m.def(
      "match",
      [](const std::string& predictions, const std::string& ground_truth, const std::string& query,
         double match_distance, const std::string& class_range, const std::string& out) {
        MatchOptions options;
        options.match_distance = match_distance;
        if (class_range == "none") {
          options.class_range = false;
        } else if (class_range != "detection_cvpr_2019") {
          ThrowUsage("class_range: '" + class_range + "' is not a class-range setting; use "
                     "\"detection_cvpr_2019\" (the devkit's ranges) or \"none\"");
        }
        auto h = std::make_shared<DetectionsHandle>();
        py::gil_scoped_release unlocked;
        for (const auto& path : {predictions, ground_truth, query}) {
          if (!path.empty() && !std::filesystem::is_regular_file(path)) throw MissingFile(path + ": no such file");
        }
        RawDetections raw = io::ReadRawInput({predictions, ground_truth, query}, {}, "predictions", "ground_truth");
        MatchedDetections matched = MatchToDetections(std::move(raw), options, predictions);
        if (!out.empty()) {
          io::WriteMatchedDetections(out, matched);
          h->path = out;
        }
        h->d = std::move(matched.detections);
        h->truth = std::move(matched.truth);
        h->truth->prediction_index = *h->d.prediction_index;
        h->query = std::move(matched.query);
        return h;
      },
      py::arg("predictions"), py::arg("ground_truth"), py::arg("query"), py::arg("match_distance"),
      py::arg("class_range"), py::arg("out"));
}

}  // namespace calib::python
