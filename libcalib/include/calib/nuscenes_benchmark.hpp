// The nuScenes detection benchmark's settings and class rules, as the
// devkit's `detection_cvpr_2019` configuration and its evaluation loop fix
// them (DESIGN sections 11 and 12).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace calib::nuscenes {

// One detection class: its evaluation range and which TP errors the devkit
// computes for it (traffic_cone has no orientation, velocity or attribute
// error; barrier no velocity or attribute error, and its orientation is
// only known up to pi).
struct DetectionClass {
  std::string_view name;
  double range;  // metres; a box counts when hypot(ego x, ego y) < range
  bool orientation_error, velocity_error, attribute_error;
  double orientation_period;  // radians
};

inline constexpr int kNumClasses = 10;
// In the devkit's order (its class_range keys), which is the order its
// means are taken in.
const std::array<DetectionClass, kNumClasses>& DetectionClasses();
// Index into DetectionClasses(), or nullopt for a name the benchmark has not.
std::optional<int> ClassIndex(std::string_view name);
// The devkit's ATTRIBUTE_NAMES.
const std::vector<std::string>& AttributeNames();

inline constexpr int kNumDistances = 4;
inline constexpr std::array<double, kNumDistances> kDistances = {0.5, 1.0, 2.0, 4.0};
inline constexpr int kTpDistanceIndex = 2;  // dist_th_tp = 2.0
inline constexpr double kMinRecall = 0.1;
inline constexpr double kMinPrecision = 0.1;
inline constexpr int kMaxBoxesPerSample = 500;
inline constexpr double kMeanApWeight = 5;
inline constexpr int kRecallPoints = 101;

// The five TP errors, in the devkit's TP_METRICS order and names.
inline constexpr int kNumTpErrors = 5;
enum class TpError { kTranslation, kScale, kOrientation, kVelocity, kAttribute };
inline constexpr std::array<std::string_view, kNumTpErrors> kTpErrorNames = {
    "trans_err", "scale_err", "orient_err", "vel_err", "attr_err"};

}  // namespace calib::nuscenes
