#include "support.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace calib::test {

std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(CALIB_TEST_TMP) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

nlohmann::json LoadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  return nlohmann::json::parse(in);
}

bool Close(const std::optional<double>& actual, const nlohmann::json& expected, double rel) {
  if (expected.is_null()) return !actual.has_value();
  if (!actual) return false;
  const double e = expected.get<double>();
  return std::abs(*actual - e) <= rel * std::max(1.0, std::abs(e));
}

Detections SmallDetections(int n) {
  Detections d;
  d.class_names = {"car", "truck", "pedestrian"};
  d.split = "val";
  d.sample.resize(n);
  d.label.resize(n);
  d.logit.resize(n);
  d.matched.resize(n);
  d.center_dist.resize(n);
  d.ego_dist = Eigen::ArrayXd(n);
  d.density = Eigen::ArrayXd(n);
  d.mean = BoxArray(n, kBoxDims);
  d.var = BoxArray(n, kBoxDims);
  d.gt = BoxArray(n, kBoxDims);
  for (int i = 0; i < n; ++i) {
    d.sample(i) = i / 2;
    d.label(i) = i % 3;
    d.logit(i) = -1.0 + 0.5 * i;
    d.matched(i) = i % 2 == 0 ? 1 : 0;
    d.center_dist(i) = d.matched(i) ? 0.1 * i : std::nan("");
    (*d.ego_dist)(i) = 5.0 + i;
    (*d.density)(i) = 0.1 * (i % 10);
    for (int k = 0; k < kBoxDims; ++k) {
      (*d.mean)(i, k) = 1.0 + k + 0.01 * i;
      (*d.var)(i, k) = 0.5 + 0.1 * k;
      (*d.gt)(i, k) = d.matched(i) ? (*d.mean)(i, k) + 0.05 * (k + 1) : std::nan("");
    }
  }
  return d;
}

CommandResult RunShell(const std::string& line) {
  CommandResult result;
  FILE* pipe = popen(("{ " + line + "; } 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t got;
  while ((got = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), got);
  const int status = pclose(pipe);
  result.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

CommandResult RunCalib(const std::string& args) {
  return RunShell(std::string("'") + CALIB_BINARY + "' " + args);
}

CompetingLoops::CompetingLoops() {
  const long cpus = std::max(1L, sysconf(_SC_NPROCESSORS_ONLN));
  for (long i = 0; i < 8 * cpus; ++i) {
    const pid_t pid = fork();
    if (pid == 0) {
      volatile unsigned long spin = 0;
      for (;;) spin = spin + 1;
    }
    if (pid > 0) pids_.push_back(pid);
  }
}

CompetingLoops::~CompetingLoops() {
  for (int pid : pids_) kill(pid, SIGKILL);
  for (int pid : pids_) waitpid(pid, nullptr, 0);
}

std::vector<Eigen::Index> AllRows(const Detections& d) {
  std::vector<Eigen::Index> rows(static_cast<size_t>(d.size()));
  for (Eigen::Index i = 0; i < d.size(); ++i) rows[static_cast<size_t>(i)] = i;
  return rows;
}

ConfidenceSlice ConfidenceSliceFrom(const nlohmann::json& c) {
  ConfidenceSlice s;
  const auto l = c["logit"].get<std::vector<double>>(), z = c["z"].get<std::vector<double>>(),
             y = c["y"].get<std::vector<double>>();
  const auto n = static_cast<Eigen::Index>(l.size());
  s.logit = Eigen::Map<const Eigen::ArrayXd>(l.data(), n);
  s.z = Eigen::Map<const Eigen::ArrayXd>(z.data(), n);
  s.y = Eigen::Map<const Eigen::ArrayXd>(y.data(), n);
  return s;
}

}  // namespace calib::test
