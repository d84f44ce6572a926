#include "options/flag_text.hpp"

#include <filesystem>
#include <sstream>

#include "calib/bootstrap_intervals.hpp"
#include "calib/error.hpp"

namespace calib::app {

IntervalKind ParseIntervalKind(std::string_view text, std::string_view flag) {
  for (IntervalKind kind : {IntervalKind::kPercentile, IntervalKind::kBasic})
    if (IntervalKindName(kind) == text) return kind;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' is not one of percentile, basic");
}

std::pair<int, int> ParseShard(std::string_view text, std::string_view flag) {
  const std::string whole(text);
  const auto slash = whole.find('/');
  if (slash != std::string::npos) {
    const auto k = ParsePlainInteger(whole.substr(0, slash), false), n = ParsePlainInteger(whole.substr(slash + 1), false);
    if (k && n && *n >= 1 && *n <= 100000 && *k >= 1 && *k <= *n)
      return {static_cast<int>(*k), static_cast<int>(*n)};
  }
  ThrowUsage(std::string(flag) + ": '" + Quoted(whole) +
             "' must be K/N with integers 1 <= K <= N <= 100000, e.g. 2/4");
}

CLI::Validator IntegerIn(std::int64_t lo, std::int64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        const auto v = ParsePlainInteger(text, lo < 0);
        if (!v || *v < lo || *v > hi) return "'" + Quoted(text) + "' must be an integer in " + range;
        return {};
      },
      "INT in " + range);
}

CLI::Validator RealIn(double lo, bool lo_open, double hi, bool hi_open) {
  const std::string range = IntervalText(lo, lo_open, hi, hi_open);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const auto v = ParsePlainDecimal(text, lo < 0.0);
        if (!v || (lo_open ? !(*v > lo) : !(*v >= lo)) || (hi_open ? !(*v < hi) : !(*v <= hi)))
          return "'" + Quoted(text) + "' must be a number in " + range;
        return {};
      },
      "NUMBER in " + range);
}

CLI::Validator Seed() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (ParseUnsignedInteger(text)) return {};
        return "'" + Quoted(text) + "' must be an integer in [0, 18446744073709551615]";
      },
      "UINT64");
}

std::vector<Eigen::Index> SelectNonEmptyPart(const Int64Array& sample, Part part, double fraction,
                                             std::string_view flag, const std::string& file) {
  if (part != Part::kAll) {
    const PartSampleCounts c = CountPartSamples(sample, fraction);
    std::ostringstream f;
    f.precision(17);
    f << fraction;
    if (c.samples > 0 && c.calib_samples == 0)
      ThrowUsage(std::string(flag) + " " + f.str() + " puts none of the " + std::to_string(c.samples) +
                 " samples of " + file + " in the calibration part (floor(fraction x " +
                 std::to_string(c.samples) + ") = 0); give at least 1/" + std::to_string(c.samples));
    if (c.samples > 0 && c.calib_samples >= c.samples)
      ThrowUsage(std::string(flag) + " " + f.str() + " leaves none of the " + std::to_string(c.samples) +
                 " samples of " + file + " in the test part; give a smaller fraction");
  }
  return SelectPart(sample, part, fraction);
}

void RefuseOutputOverInput(const std::string& out, std::string_view out_flag, const std::string& in,
                           std::string_view in_flag) {
  if (out == "-" || out.empty() || in.empty()) return;
  std::error_code ec;
  if (std::filesystem::equivalent(out, in, ec) && !ec) {
    ThrowUsage(std::string(out_flag) + " " + out + " is the same file as " + std::string(in_flag) + " " +
               in + ": calib never writes over its input; choose another output path");
  }
}

}  // namespace calib::app
