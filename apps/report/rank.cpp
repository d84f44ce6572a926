#include "report/rank.hpp"

#include <algorithm>
#include <map>
#include <sstream>
#include <tuple>

#include "calib/calibrators.hpp"
#include "calib/variance_maps.hpp"

namespace calib::report {

std::string NaiveOf(const std::string& method) { return method.rfind("DA-", 0) == 0 ? method.substr(3) : ""; }

std::string FamilyOf(const std::string& method) {
  const std::string naive = NaiveOf(method);
  return naive.empty() ? method : naive;
}

std::string FamilyColour(const std::string& family) {
  // Okabe-Ito: distinguishable with the common colour-vision deficiencies.
  static const std::map<std::string, std::string> colours = {
      {"TS", "#0072B2"}, {"PS", "#E69F00"}, {"IR", "#009E73"},   {"HB", "#CC79A7"},
      {"Depth", "#D55E00"}, {"Beta", "#56B4E9"}, {"uncalibrated", kUncalibratedColour}};
  const auto it = colours.find(family);
  return it == colours.end() ? "#7F7F7F" : it->second;
}

namespace {

// Position of a method in the library's list of its task (unknown ones last).
int MethodRank(const Result& r) {
  int k = 0;
  if (r.task == "classification") {
    for (ClsMethod m : kAllClsMethods) {
      if (ClsMethodName(m) == r.method) return k;
      ++k;
    }
  } else {
    for (RegMethod m : kAllRegMethods) {
      if (RegMethodName(m) == r.method) return k;
      ++k;
    }
  }
  return 1000;
}

}  // namespace

void SortResults(std::vector<Result>& results) {
  auto key = [](const Result& r) {
    return std::make_tuple(r.calibrated, r.task, MethodRank(r), r.method, r.scope != "global", r.scope, r.gamma,
                           r.id, r.split);
  };
  std::stable_sort(results.begin(), results.end(),
                   [&](const Result& a, const Result& b) { return key(a) < key(b); });
}

std::string RowLabel(const Result& r) {
  if (!r.calibrated) return "uncalibrated";
  std::ostringstream s;
  s << r.method << " " << r.scope;
  if (r.DensityAware()) s << " g=" << r.gamma;
  return s.str();
}

std::string NaiveId(const Result& r) {
  const std::string naive = NaiveOf(r.method);
  if (!r.calibrated || naive.empty()) return {};
  return std::string(r.task == "classification" ? "cls-" : "reg-") + naive + "-" + r.scope;
}

std::optional<ShiftSplit> ParseShiftSplit(const std::string& split) {
  const auto dash = split.rfind('-');
  if (dash == std::string::npos || dash == 0 || dash + 1 == split.size()) return std::nullopt;
  const std::string tail = split.substr(dash + 1);
  if (!std::all_of(tail.begin(), tail.end(), [](char c) { return c >= '0' && c <= '9'; }) || tail.size() > 6)
    return std::nullopt;
  return ShiftSplit{split.substr(0, dash), std::stoi(tail)};
}

const Result* Find(const std::vector<Result>& results, const std::string& id, const std::string& split) {
  for (const auto& r : results)
    if (r.id == id && r.split == split) return &r;
  return nullptr;
}

}  // namespace calib::report
