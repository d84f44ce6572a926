#include "calib/nuscenes_benchmark.hpp"

#include "calib/math.hpp"

namespace calib::nuscenes {

const std::array<DetectionClass, kNumClasses>& DetectionClasses() {
  constexpr double kTwoPi = 2 * math::kPi;
  static const std::array<DetectionClass, kNumClasses> classes = {{
      {"car", 50, true, true, true, kTwoPi},
      {"truck", 50, true, true, true, kTwoPi},
      {"bus", 50, true, true, true, kTwoPi},
      {"trailer", 50, true, true, true, kTwoPi},
      {"construction_vehicle", 50, true, true, true, kTwoPi},
      {"pedestrian", 40, true, true, true, kTwoPi},
      {"motorcycle", 40, true, true, true, kTwoPi},
      {"bicycle", 40, true, true, true, kTwoPi},
      {"traffic_cone", 30, false, false, false, kTwoPi},
      {"barrier", 30, true, false, false, math::kPi},
  }};
  return classes;
}

std::optional<int> ClassIndex(std::string_view name) {
  const auto& classes = DetectionClasses();
  for (int c = 0; c < kNumClasses; ++c)
    if (classes[static_cast<size_t>(c)].name == name) return c;
  return std::nullopt;
}

const std::vector<std::string>& AttributeNames() {
  static const std::vector<std::string> names = {
      "pedestrian.moving",   "pedestrian.sitting_lying_down", "pedestrian.standing",
      "cycle.with_rider",    "cycle.without_rider",           "vehicle.moving",
      "vehicle.parked",      "vehicle.stopped"};
  return names;
}

}  // namespace calib::nuscenes
