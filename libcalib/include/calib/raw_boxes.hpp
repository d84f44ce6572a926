// A detector's raw output and its ground truth, before matching (DESIGN
// section 11): boxes with their sample, class, velocity and attribute, in
// structure-of-arrays form. The readers of io/ (HDF5 `calib.predictions`,
// nuScenes JSON) return these; libcalib matches them (matching.hpp) and
// measures detection quality (detection_metrics.hpp).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "calib/detections.hpp"

namespace calib {

// vx, vy in m/s; NaN where the velocity is not known (the devkit's NaN
// velocities: its velocity error ignores them).
using VelocityArray = Eigen::Array<double, Eigen::Dynamic, 2>;
// The box centre relative to the ego vehicle, x and y: what class ranges
// measure (the devkit's ego_translation).
using EgoOffsetArray = Eigen::Array<double, Eigen::Dynamic, 2>;
// Query feature vectors, one row per prediction.
using QueryArray = Eigen::Array<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rows common to predictions and ground truth.
struct BoxSet {
  Int64Array sample;            // sample index, shared by predictions and ground truth
  Eigen::ArrayXi label;         // index into the class names
  BoxArray box;                 // x y z l w h yaw, one frame for predictions and ground truth
  VelocityArray velocity;       // NaN where not known
  Eigen::ArrayXi attribute;     // index into the attribute names; -1 where none
  EgoOffsetArray ego_offset;    // centre minus ego position, x and y

  Eigen::Index size() const { return label.size(); }
};

struct GroundTruth : BoxSet {
  // Lidar plus radar points in the box; 0 drops the box, -1 means unknown
  // (the devkit's default, kept).
  Eigen::ArrayXi num_pts;
};

struct Predictions : BoxSet {
  Eigen::ArrayXd score;                   // what matching ranks by, in [0, 1]
  std::optional<Eigen::ArrayXd> logit;    // where given; else the detections' logit is logit(score)
  std::optional<BoxArray> var;            // sigma^2, kappa in column 6 (DESIGN section 3)
  std::optional<Eigen::ArrayXd> density;
  std::optional<Eigen::ArrayXd> z_dens;
  std::optional<QueryArray> query;
};

// One split's predictions and ground truth, as a reader returns them.
struct RawDetections {
  std::vector<std::string> class_names;      // label -> name (nuScenes detection names)
  std::vector<std::string> attribute_names;  // attribute -> name
  // Sample index -> token, in sequence order; empty when the input names no
  // tokens (sample values are then frame indices).
  std::vector<std::string> sample_tokens;
  Predictions predictions;
  GroundTruth ground_truth;
  std::string split, corruption;
  std::optional<std::int64_t> severity;
};

// What detection quality (DESIGN section 12) needs of a matched split beyond
// DESIGN section 3, which `calib match` keeps in the detections file: the
// ground truth as the devkit evaluates it (after the class-range and num_pts
// filters) in /ground_truth, and per detection row the score it was ranked
// by, its velocity and its attribute (/detections/score, velocity,
// attribute).
struct DetectionTruth {
  GroundTruth ground_truth;
  std::vector<std::string> attribute_names;
  std::vector<std::string> sample_tokens;  // empty when the input named none
  Eigen::ArrayXd score;                    // one per detection row
  VelocityArray velocity;
  Eigen::ArrayXi attribute;
  Int64Array prediction_index;             // empty where the file has none
  bool class_range = true;                 // false: `calib match --class-range none`
};

// The yaw of a rotation quaternion (w, x, y, z) as the nuScenes devkit takes
// it (quaternion_yaw of pyquaternion's rotation matrix): the direction of
// the rotated x axis in the xy plane. The quaternion is normalised first
// unless its squared norm is within 1e-14 of 1, as pyquaternion does.
double QuaternionYaw(double w, double x, double y, double z);

// How the checks below pass over the rows when every row is valid (the
// usual case; a failing row is then found by one loop that names it):
// kSerial on this thread, kParallel in blocks on the TBB pool. The readers
// check serially: they call these between two guarded reads, and no pool
// thread may be running at a fork (io/src/joined_parallel_for.hpp).
enum class RowPasses { kSerial, kParallel };

// The first broken rule of a box set: finite centre, positive finite sizes,
// finite yaw, label in [0, num_classes), attribute in [-1, num_attributes),
// finite ego offset, velocity finite or NaN (not infinite), equal lengths.
// `dataset` prefixes the dataset names of the violation ("predictions",
// "ground_truth").
std::optional<Violation> FindBoxViolation(const BoxSet& boxes, int num_classes, int num_attributes,
                                          const std::string& dataset, RowPasses passes = RowPasses::kSerial);

// The first non-finite entry of query features (row and column), or none;
// `dataset` names them in the violation.
std::optional<Violation> FindQueryViolation(const QueryArray& query, const std::string& dataset);

// The same, plus the predictions' rules (score in [0, 1], finite logit,
// positive finite var, density in [0, 1], finite z_dens, finite query, one
// row each) or the ground truth's (num_pts >= -1).
std::optional<Violation> FindPredictionViolation(const Predictions& p, int num_classes,
                                                 int num_attributes, RowPasses passes = RowPasses::kSerial);
std::optional<Violation> FindGroundTruthViolation(const GroundTruth& g, int num_classes,
                                                  int num_attributes, RowPasses passes = RowPasses::kSerial);

}  // namespace calib
