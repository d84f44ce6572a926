#include "report/refit.hpp"

#include "calib/error.hpp"

namespace calib::report {
namespace {

using nlohmann::json;

[[noreturn]] void Bad(const std::filesystem::path& file, const std::string& what) {
  ThrowInvalidData(file.string() + ": refit_spread" + what +
                   "; re-run calib sweep --refit-bootstrap into a fresh --out folder");
}

}  // namespace

std::optional<FigureInterval> RefitFigures::Interval(const std::string& figure) const {
  const auto it = intervals.find(figure);
  if (it == intervals.end()) return std::nullopt;
  return it->second;
}

RefitFigures RefitFiguresFromJson(const json& j, const std::filesystem::path& file) {
  RefitFigures out;
  if (!j.contains("refit_spread")) return out;
  const json& spread = j["refit_spread"];
  if (!spread.is_object() || !spread.contains("replicates") || !spread["replicates"].is_number_integer() ||
      !spread.contains("confidence") || !spread["confidence"].is_number() || !spread.contains("figures") ||
      !spread["figures"].is_object())
    Bad(file, " lacks replicates, confidence or figures");
  out.present = true;
  out.replicates = spread["replicates"].get<int>();
  out.confidence = spread["confidence"].get<double>();
  for (const auto& [name, figure] : spread["figures"].items()) {
    if (figure.is_null()) continue;  // a refit left it undefined
    const json interval = figure.is_object() ? figure.value("interval", json()) : json();
    if (!interval.is_array() || interval.size() != 2 || !interval[0].is_number() || !interval[1].is_number() ||
        !(interval[0].get<double>() <= interval[1].get<double>()))
      Bad(file, ".figures." + name + ".interval is not an interval [lo, hi] with lo <= hi");
    out.intervals[name] = {interval[0].get<double>(), interval[1].get<double>()};
  }
  return out;
}

}  // namespace calib::report
