// The detections of one split in structure-of-arrays form (DESIGN section 3).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/definitions/artefact_model.hpp"

namespace calib {

// The seven regression outputs: x, y, z, l, w, h (metres) and yaw (rad), in
// the order of kOutputNames.
inline constexpr int kBoxDims = kNumOutputs;
inline constexpr int kYawColumn = 6;

// Column-major N x 7: each output is contiguous, which is how every
// per-output metric and calibrator reads it.
using BoxArray = Eigen::Array<double, Eigen::Dynamic, kBoxDims>;
using BoxArrayF = Eigen::Array<float, Eigen::Dynamic, kBoxDims>;
using ByteArray = Eigen::Array<std::uint8_t, Eigen::Dynamic, 1>;
using Int64Array = Eigen::Array<std::int64_t, Eigen::Dynamic, 1>;

// mean, var and gt in the file's float32, for a reader that asked for them
// (io::ReadOptions::float32_boxes, which `calib evaluate` sets): half the
// memory of BoxArray, and every value widens exactly to the double the
// BoxArray members would hold. Empty unless asked for.
struct Float32Boxes {
  std::optional<BoxArrayF> mean, var, gt;
};

struct Detections {
  // Root attributes.
  std::vector<std::string> class_names;
  std::string split;                  // empty when the file has none
  std::string corruption;             // empty when not a shifted split
  std::optional<std::int64_t> severity;

  // Required, one row per detection.
  Int64Array sample;
  Eigen::ArrayXi label;
  Eigen::ArrayXd logit;
  ByteArray matched;
  // NaN where unmatched.
  Eigen::ArrayXd center_dist;

  // Optional; std::nullopt when the file lacks the dataset.
  std::optional<Eigen::ArrayXd> ego_dist;
  std::optional<Eigen::ArrayXd> density;
  // Where `density` was scored from the queries by a density model (`calib
  // density score`, `calib match --density-model`): that model (the
  // attributes model_sha256 and model_estimator of /detections/density).
  std::optional<DensityModelRef> density_model;
  std::optional<Eigen::ArrayXd> z_dens;
  std::optional<BoxArray> mean;
  std::optional<BoxArray> var;  // sigma^2; column 6 is the yaw concentration
  std::optional<BoxArray> gt;   // NaN rows where unmatched
  std::optional<Eigen::ArrayXd> score_calibrated;
  std::optional<BoxArray> var_calibrated;
  // Written by `calib match` (DESIGN section 11): each row's raw prediction.
  std::optional<Int64Array> prediction_index;
  // Where a reader asked for float32 boxes and the file stores them so, the
  // boxes are here and mean, var and gt above stay std::nullopt.
  Float32Boxes f32;

  Eigen::Index size() const { return logit.size(); }
  int num_classes() const { return static_cast<int>(class_names.size()); }
  bool has_boxes() const { return mean && var && gt; }
  // mean, var and gt are all present, in either storage.
  bool has_any_boxes() const {
    return (mean || f32.mean) && (var || f32.var) && (gt || f32.gt);
  }
};

// One broken rule: the dataset, the row (-1 when the rule is not about a row)
// and what was wrong, phrased so that a user can fix the file.
struct Violation {
  std::string dataset;
  Eigen::Index row = -1;
  std::string rule;
};

// Checks every row rule of DESIGN section 3 on rows [begin, end): labels in
// range, finite logits, matched in {0, 1}, finite centre distance and ground
// truth on matched rows, positive finite variances and kappa, non-negative
// finite ego distance, density in [0, 1], calibrated scores in [0, 1].
// Shapes must already agree. Returns the first violation, if any.
std::optional<Violation> FindRowViolation(const Detections& d,
                                          Eigen::Index begin,
                                          Eigen::Index end);

// Checks shapes and attributes (equal lengths, at least one class name).
std::optional<Violation> FindShapeViolation(const Detections& d);

// Well-formed UTF-8 (no overlong forms, surrogates or values above
// U+10FFFF): names travel into JSON outputs, which must be UTF-8.
bool IsValidUtf8(std::string_view s);

// The rules of DESIGN section 3 on class_names, for every path that takes
// them (the file reader, Python's Detections and estimators): at least one
// name, every name non-empty (it heads a table row and keys a JSON object)
// and valid UTF-8, no name twice.
std::optional<Violation> FindClassNamesViolation(const std::vector<std::string>& names);

// Detections that `mean`, `var` and `gt` mark as partially present, or an
// empty string when all three or none are there. Used to explain why the
// regression figures are absent.
std::string DescribeMissingBoxes(const Detections& d);

}  // namespace calib
