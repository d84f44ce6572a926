// The devkit fixtures of tests/golden/nuscenes (made by
// make_detection_golden.py): a test's own reading of their JSON into
// RawDetections, independent of calib's JSON reader (which has its own
// tests on the same files).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/raw_boxes.hpp"

namespace calib::test {

std::filesystem::path NuScenesFixtureDir();
// Every scenario name, in the order the script writes them.
std::vector<std::string> NuScenesScenarios();

struct NuScenesFixture {
  RawDetections raw;              // class_names are the devkit's ten, in its order
  nlohmann::json expected;        // NAME.expected.json
  // Per prediction row and ground-truth row: its sample token and its index
  // within the sample (the fixtures' keys).
  std::vector<std::pair<std::string, int>> pred_key, gt_key;
  bool class_range = true;
};

// Reads NAME.results.json and NAME.gt.json (ego offsets from the poses the
// expected file records, computed as the devkit's add_center_dist does).
NuScenesFixture LoadNuScenesFixture(const std::string& name);

}  // namespace calib::test
