// calib report: the frame bootstrap's figures in a metrics file (calib sweep
// --bootstrap; DESIGN section 14): each figure's interval and the paired
// comparisons, read generically by figure name so that any column a table
// shows (a calibration metric, or detection quality's mean_ap and nd_score
// from the `detection` member) gets its half-width the same way.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>

namespace calib::report {

struct FigureInterval {
  double lo = 0, hi = 0;
  double HalfWidth() const { return (hi - lo) / 2; }
};

struct BootstrapFigures {
  bool present = false;  // the file has a `bootstrap` record
  double confidence = 0.95;
  std::map<std::string, FigureInterval> intervals;  // by figure name; undefined ones missing
  // The interval of a - b, by (b's id, figure); a is the file's own result.
  std::map<std::pair<std::string, std::string>, FigureInterval> comparisons;

  std::optional<FigureInterval> Interval(const std::string& figure) const;
  std::optional<FigureInterval> Against(const std::string& b, const std::string& figure) const;
};

// The file's `intervals`, `detection.intervals`, `comparisons` and
// `bootstrap` members (all absent: present false); throws InvalidData naming
// `file` and the member for malformed ones.
BootstrapFigures BootstrapFiguresFromJson(const nlohmann::json& j, const std::filesystem::path& file);

}  // namespace calib::report
