// Shared helpers of the test suite.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/detections.hpp"
#include "calib/objectives/confidence_objectives.hpp"

namespace calib::test {

// A fresh, empty folder under the build tree for one test.
std::filesystem::path TempDir(const std::string& name);

nlohmann::json LoadJson(const std::filesystem::path& path);

// |a - b| <= 1e-9 * max(1, |b|), or both absent (JSON null / nullopt).
bool Close(const std::optional<double>& actual, const nlohmann::json& expected,
           double rel = 1e-9);

// A small valid detections table with every optional dataset: n rows over
// three classes, every second row matched.
Detections SmallDetections(int n = 8);

// Every row index of d, in order.
std::vector<Eigen::Index> AllRows(const Detections& d);

// A confidence slice from a golden case's "logit", "z" and "y" arrays.
ConfidenceSlice ConfidenceSliceFrom(const nlohmann::json& c);

struct CommandResult {
  int exit_status = -1;
  std::string output;  // stdout and stderr together
};
// Runs the calib binary with `args` (a shell-quoted string).
CommandResult RunCalib(const std::string& args);
// Runs a whole shell command line; stdout and stderr of the line together.
CommandResult RunShell(const std::string& line);

// Busy processes that compete for every CPU while the object lives, eight
// for each CPU: a process of the test then gets about an eighth of a CPU.
class CompetingLoops {
 public:
  CompetingLoops();
  ~CompetingLoops();
  CompetingLoops(const CompetingLoops&) = delete;
  CompetingLoops& operator=(const CompetingLoops&) = delete;

 private:
  std::vector<int> pids_;
};

}  // namespace calib::test
