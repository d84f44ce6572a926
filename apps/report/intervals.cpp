#include "report/intervals.hpp"

#include "calib/error.hpp"

namespace calib::report {
namespace {

using nlohmann::json;

[[noreturn]] void Bad(const std::filesystem::path& file, const std::string& what) {
  ThrowInvalidData(file.string() + ": " + what + "; re-run calib sweep --bootstrap into a fresh --out folder");
}

// [lo, hi] of finite numbers, lo <= hi, or null (nullopt).
std::optional<FigureInterval> ParseInterval(const json& v, const std::filesystem::path& file,
                                            const std::string& member) {
  if (v.is_null()) return std::nullopt;
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number() ||
      !(v[0].get<double>() <= v[1].get<double>()))
    Bad(file, member + " is not an interval [lo, hi] with lo <= hi, nor null");
  return FigureInterval{v[0].get<double>(), v[1].get<double>()};
}

void ReadIntervals(const json& j, const std::filesystem::path& file, const std::string& where,
                   std::map<std::string, FigureInterval>* out) {
  if (!j.is_object()) Bad(file, where + " is not an object");
  for (const auto& [name, value] : j.items())
    if (const auto i = ParseInterval(value, file, where + "." + name)) (*out)[name] = *i;
}

}  // namespace

std::optional<FigureInterval> BootstrapFigures::Interval(const std::string& figure) const {
  const auto it = intervals.find(figure);
  if (it == intervals.end()) return std::nullopt;
  return it->second;
}

std::optional<FigureInterval> BootstrapFigures::Against(const std::string& b, const std::string& figure) const {
  const auto it = comparisons.find({b, figure});
  if (it == comparisons.end()) return std::nullopt;
  return it->second;
}

BootstrapFigures BootstrapFiguresFromJson(const json& j, const std::filesystem::path& file) {
  BootstrapFigures out;
  if (!j.contains("bootstrap")) return out;
  const json& record = j["bootstrap"];
  if (!record.is_object() || !record.contains("confidence") || !record["confidence"].is_number())
    Bad(file, "member 'bootstrap' has no confidence");
  out.present = true;
  out.confidence = record["confidence"].get<double>();
  if (j.contains("intervals")) ReadIntervals(j["intervals"], file, "intervals", &out.intervals);
  if (j.contains("detection") && j["detection"].is_object() && j["detection"].contains("intervals"))
    ReadIntervals(j["detection"]["intervals"], file, "detection.intervals", &out.intervals);
  if (!j.contains("comparisons")) return out;
  if (!j["comparisons"].is_array()) Bad(file, "member 'comparisons' is not a list");
  for (const json& c : j["comparisons"]) {
    if (!c.is_object() || !c.contains("b") || !c["b"].is_string() || !c.contains("metric") ||
        !c["metric"].is_string() || !c.contains("interval"))
      Bad(file, "a 'comparisons' entry lacks b, metric or interval");
    const std::string metric = c["metric"].get<std::string>();
    if (const auto i = ParseInterval(c["interval"], file, "comparisons[" + metric + "].interval"))
      out.comparisons[{c["b"].get<std::string>(), metric}] = *i;
  }
  return out;
}

}  // namespace calib::report
