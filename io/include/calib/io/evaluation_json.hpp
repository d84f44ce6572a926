// The machine-readable evaluation of DESIGN section 9 (`calib evaluate --json`).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/evaluate.hpp"

namespace calib::io {

// How much curve data goes with the figures. Per-class curves are what
// `calib evaluate --json` documents; a sweep writes only the pooled curves
// that the report draws unless asked for more (--full-curves), which keeps a
// metrics file in tens of kilobytes instead of megabytes.
enum class CurveDetail {
  kPerClass,  // per_class[*].per_threshold[*].curves and pooled_curves
  kPooled,    // pooled_curves only
};

// What was evaluated, recorded beside the figures.
struct EvaluationContext {
  std::string path;
  std::string sha256;  // empty: not recorded
  // A raw source's record (io::SourceRecord: form, files, match); null for
  // a detections file.
  nlohmann::json source;
  std::string part;
  double calib_fraction = 0.4;
  Eigen::Index n_detections = 0;  // rows of the part
  std::string label;              // "uncalibrated" or an artefact's name
  std::string confidence_source;
  std::string variance_source;
  std::string regression_absent_reason;
  std::string mca_variant = "design";
  CurveDetail curves = CurveDetail::kPerClass;
};

// {"metrics", "per_threshold", "per_class", "absent", ...}: metric values are
// numbers or null where absent, at full double precision. When the evaluation
// kept its curves, `pooled_curves` holds per threshold the reliability bins
// pooled over classes (by count) and the centre's coverage curve (x, y, z
// averaged, classes pooled by true positives), rounded to 4 significant
// digits; with CurveDetail::kPerClass each class's bins and curves as well.
nlohmann::json EvaluationToJson(const Evaluation& e, const std::vector<std::string>& class_names,
                                const EvaluationContext& context);

// The same header (schema, label, input) for `calib evaluate
// --detection-only`: "detection_only": true, the class names, and no
// calibration figures (the caller adds `detection`).
nlohmann::json DetectionOnlyEvaluationToJson(const std::vector<std::string>& class_names,
                                             const EvaluationContext& context);

}  // namespace calib::io
