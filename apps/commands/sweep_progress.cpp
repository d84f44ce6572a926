// calib sweep's progress (sweep_progress.hpp).
#include "commands/sweep_progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace calib::app {
namespace {

std::string Duration(double seconds) {
  std::ostringstream s;
  const auto total = static_cast<long>(seconds);
  if (total >= 3600) s << total / 3600 << "h";
  if (total >= 60) s << (total / 60) % 60 << "m";
  s << std::setw(total >= 60 ? 2 : 1) << std::setfill('0') << total % 60 << "s";
  return s.str();
}

std::string Timestamp() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buffer;
}

}  // namespace

Progress::Progress(const std::vector<double>& costs, int parallel, std::filesystem::path log)
    : total_(costs.size()), parallel_(std::max(parallel, 1)), log_(std::move(log)), tty_(isatty(STDERR_FILENO)) {
  for (double c : costs) not_started_ += c;
  start_ = std::chrono::steady_clock::now();
}

void Progress::Start(size_t job, double cost) {
  std::lock_guard<std::mutex> lock(mutex_);
  not_started_ -= cost;
  running_[job] = {cost, std::chrono::steady_clock::now()};
}

void Progress::Done(size_t job, const std::string& id, const std::string& status, double seconds, double spent,
                    const std::vector<std::string>& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++done_;
  running_.erase(job);
  seconds_ += seconds;
  spent_ += spent;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  std::string reasons;
  for (const auto& w : why) reasons += (reasons.empty() ? ": " : "; ") + w;
  std::ofstream(log_, std::ios::app) << Timestamp() << " " << status << " " << id << " " << std::fixed
                                     << std::setprecision(2) << seconds << " s" << reasons << "\n";
  const double eta = SecondsLeft(now);
  std::cerr << (tty_ ? "\r" : "") << "sweep: " << done_ << "/" << total_ << " jobs done, " << Duration(elapsed)
            << " elapsed, ETA " << Duration(eta) << "  " << (tty_ ? "" : "\n") << std::flush;
}

double Progress::SecondsLeft(std::chrono::steady_clock::time_point now) const {
  if (spent_ <= 0) return 0.0;
  const double per_cost = seconds_ / spent_;
  double left = per_cost * not_started_;
  for (const auto& [j, r] : running_)
    left += std::max(0.0, per_cost * r.cost - std::chrono::duration<double>(now - r.start).count());
  return left / parallel_;
}

void Progress::Finish() {
  if (tty_) std::cerr << "\n";
}

}  // namespace calib::app
