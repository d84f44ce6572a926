// calib report, step 2: the order of rows, each method's family and naive
// counterpart, the colour of a family, and the corruption/severity of a split.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "report/scan.hpp"

namespace calib::report {

inline constexpr const char* kInDistributionSplit = "val-test";

// "TS" for DA-TS; empty for a method without the DA- prefix.
std::string NaiveOf(const std::string& method);
// The naive method of a family: TS for TS and DA-TS.
std::string FamilyOf(const std::string& method);
// One colour per family, the same for both tasks and on every chart.
std::string FamilyColour(const std::string& family);
inline constexpr const char* kUncalibratedColour = "#222222";

// Uncalibrated first, then each task's methods in the library's order,
// global before class-wise, gammas ascending; ties by id and split.
void SortResults(std::vector<Result>& results);

// "uncalibrated", "TS global", "DA-PS classwise g=0.2".
std::string RowLabel(const Result& r);

// The id of r's naive counterpart (same task and scope), or empty.
std::string NaiveId(const Result& r);

struct ShiftSplit {
  std::string corruption;
  int severity = 0;
};
// "fog-2" -> {fog, 2}; nullopt for names without a numeric -<severity> suffix.
std::optional<ShiftSplit> ParseShiftSplit(const std::string& split);

// The result of `id` on `split`, or nullptr.
const Result* Find(const std::vector<Result>& results, const std::string& id, const std::string& split);

}  // namespace calib::report
