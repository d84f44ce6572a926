// calib sweep's progress on stderr and in sweep.log. The estimate of the
// time left comes from the jobs' expected costs (fit_cost.hpp plus the
// evaluations), not from job counts: s, the seconds a job took per unit of
// expected cost, is measured on the jobs finished; the time left is s x (the
// expected cost of the jobs not started, plus what remains of the running
// ones) divided by the jobs running at once.
#pragma once

#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace calib::app {

class Progress {
 public:
  Progress(const std::vector<double>& costs, int parallel, std::filesystem::path log);

  void Start(size_t job, double cost);

  // `spent`: the expected cost of what the job ran (0 when it kept every
  // output), so that s stays seconds per unit of work done.
  void Done(size_t job, const std::string& id, const std::string& status, double seconds, double spent,
            const std::vector<std::string>& why);

  void Finish();

 private:
  // The seconds left, by the estimate above; the caller holds mutex_.
  double SecondsLeft(std::chrono::steady_clock::time_point now) const;

  struct Running {
    double cost;
    std::chrono::steady_clock::time_point start;
  };
  size_t total_, done_ = 0;
  int parallel_;
  double not_started_ = 0.0, seconds_ = 0.0, spent_ = 0.0;
  std::map<size_t, Running> running_;
  std::filesystem::path log_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
};

}  // namespace calib::app
