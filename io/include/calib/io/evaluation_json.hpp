// The machine-readable evaluation of DESIGN section 9 (`calib evaluate --json`).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/evaluate.hpp"

namespace calib::io {

// What was evaluated, recorded beside the figures.
struct EvaluationContext {
  std::string path;
  std::string sha256;  // empty: not recorded
  std::string part;
  double calib_fraction = 0.4;
  Eigen::Index n_detections = 0;  // rows of the part
  std::string label;              // "uncalibrated" or an artefact's name
  std::string confidence_source;
  std::string variance_source;
  std::string regression_absent_reason;
  std::string mca_variant = "design";
};

// {"metrics", "per_threshold", "per_class", "absent", ...}: metric values are
// numbers or null where absent. Reliability bins and coverage curves are
// included when the evaluation kept them.
nlohmann::json EvaluationToJson(const Evaluation& e, const std::vector<std::string>& class_names,
                                const EvaluationContext& context);

}  // namespace calib::io
