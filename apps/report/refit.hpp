// calib report: the refit spread in a metrics file (calib sweep
// --refit-bootstrap R; docs/sweep.md "Refit spread"): each figure's
// percentile interval over the R refits of the calibrator, which the tables
// show beside the frame bootstrap's.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "report/intervals.hpp"

namespace calib::report {

struct RefitFigures {
  bool present = false;  // the file has a `refit_spread` member
  int replicates = 0;
  double confidence = 0.95;
  std::map<std::string, FigureInterval> intervals;  // by figure name; undefined ones missing

  std::optional<FigureInterval> Interval(const std::string& figure) const;
};

// The file's `refit_spread` member (absent: present false); throws
// InvalidData naming `file` and the member for a malformed one.
RefitFigures RefitFiguresFromJson(const nlohmann::json& j, const std::filesystem::path& file);

}  // namespace calib::report
