#include "report/rank.hpp"

#include <algorithm>
#include <map>
#include <sstream>
#include <tuple>

#include "calib/calibrators.hpp"
#include "calib/definitions/maps.hpp"

namespace calib::report {
namespace {

// The traits of a method named in a metrics file, or nullptr.
const maps::MethodTraits* TraitsNamed(const std::string& task, const std::string& method) {
  if (task == "classification") {
    if (const auto m = maps::FindMethod<ClsMethod>(method)) return &maps::TraitsOf(*m);
  } else if (const auto m = maps::FindMethod<RegMethod>(method)) {
    return &maps::TraitsOf(*m);
  }
  return nullptr;
}

// The density-free methods of both tasks in table order, each name once:
// a family's colour is its place here.
std::vector<std::string> Families() {
  std::vector<std::string> out;
  auto add = [&](const maps::MethodTraits& t) {
    if (!t.density_aware && std::find(out.begin(), out.end(), t.name) == out.end()) out.push_back(t.name);
  };
  for (ClsMethod m : kAllClsMethods) add(maps::TraitsOf(m));
  for (RegMethod m : kAllRegMethods) add(maps::TraitsOf(m));
  return out;
}

}  // namespace

std::string NaiveOf(const std::string& method) {
  // The baseline of the method table; a name of either task serves (the
  // density-aware methods of both tasks name theirs the same way).
  for (const char* task : {"classification", "regression"})
    if (const maps::MethodTraits* t = TraitsNamed(task, method)) return t->baseline;
  return "";
}

std::string FamilyOf(const std::string& method) {
  const std::string naive = NaiveOf(method);
  return naive.empty() ? method : naive;
}

std::string FamilyColour(const std::string& family) {
  if (family == "uncalibrated") return kUncalibratedColour;
  // Okabe-Ito: distinguishable with the common colour-vision deficiencies.
  static const char* const kPalette[] = {"#0072B2", "#E69F00", "#009E73", "#CC79A7",
                                         "#56B4E9", "#D55E00", "#F0E442"};
  static const std::vector<std::string> families = Families();
  const auto it = std::find(families.begin(), families.end(), family);
  const auto k = static_cast<size_t>(it - families.begin());
  return it == families.end() || k >= std::size(kPalette) ? "#7F7F7F" : kPalette[k];
}

namespace {

// The method table's order within a task, density-free methods first (the
// paper's order: TS, PS, IR, HB, Beta, DA-TS, DA-PS, DA-IR; TS, Depth,
// DA-TS); unknown names last.
int MethodRank(const Result& r) {
  int k = 0;
  for (bool density_aware : {false, true}) {
    auto rank_in = [&](auto methods) -> int {
      for (auto m : methods) {
        const maps::MethodTraits& t = maps::TraitsOf(m);
        if (t.density_aware != density_aware) continue;
        if (t.name == r.method) return k;
        ++k;
      }
      return -1;
    };
    const int found = r.task == "classification" ? rank_in(kAllClsMethods) : rank_in(kAllRegMethods);
    if (found >= 0) return found;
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
