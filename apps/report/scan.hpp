// calib report, step 1: read a sweep's metrics/*.json into typed results.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "report/intervals.hpp"
#include "report/refit.hpp"

namespace calib::report {

// One metrics file: one calibrator (or the detector as is) on one split.
struct Result {
  std::string id;     // "uncalibrated" or the artefact's id, e.g. cls-DA-PS-classwise-g0.2
  std::string split;  // "val-test" or a shifted split, <corruption>-<severity>
  bool calibrated = false;
  std::string task;  // "classification" or "regression" (calibrated only)
  std::string method, scope;
  double gamma = 0;
  // Headline figures; absent ones missing. Beside the calibration figures,
  // detection quality's "map" and "nds" (in percent) where the split has
  // ground truth.
  std::map<std::string, double> metrics;
  std::vector<double> thresholds;
  nlohmann::json pooled_curves;  // null when the file has none
  std::string data_path, data_part;  // the split's detections file and part
  std::string data_sha256;            // its digest as measured (empty: not recorded)
  nlohmann::json data_source;         // a raw source's record (input.source), else null
  double calib_fraction = 0.4;
  std::filesystem::path file;
  BootstrapFigures bootstrap;  // intervals and comparisons (calib sweep --bootstrap)
  RefitFigures refit;          // the refits' intervals (calib sweep --refit-bootstrap)

  std::optional<double> Metric(const std::string& name) const;
  // From the method table (the uncalibrated detector is neither).
  bool DensityAware() const;
  // Whether gamma changes this method's map (DA-IR's does not): the gamma
  // ablation's tables and plots show only these.
  bool UsesGamma() const;
};

struct Scan {
  std::vector<Result> results;
  std::vector<std::string> notes;  // what the page should say was left out
};

// Every metrics/*.json of `dir` (other names, e.g. temporary files of a killed
// run, are skipped). Throws InvalidData naming the file and member for a file
// that is not a calib evaluation, and when there is nothing to report.
Scan ScanResults(const std::filesystem::path& dir);

// One file's object, for tests; `file` names it in errors.
Result ResultFromJson(const nlohmann::json& j, const std::filesystem::path& file);

}  // namespace calib::report
