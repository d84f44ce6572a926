// The HTML page of calib report: reliability diagrams, coverage curves,
// Mahalanobis CDFs and density histograms as inline SVG (opens offline).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace calib::app {

struct ReportFile {
  std::string split, label, label_id, task;
  bool calibrated = false;
  nlohmann::json json;  // the metrics file
};

// `artefact_dir` holds the sweep's artefacts (for the calibrated CDFs).
std::string ReportHtml(const std::vector<ReportFile>& files, const std::filesystem::path& artefact_dir);

}  // namespace calib::app
