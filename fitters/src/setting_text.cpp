#include "calib/fitters/setting_text.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "calib/error.hpp"

namespace calib {
namespace {

double RoundTo12(double v) { return std::round(v * 1e12) / 1e12; }

double GridNumber(const std::string& token, std::string_view flag, std::string_view whole) {
  const auto v = ParsePlainDecimal(token, false);
  if (!v) {
    ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(whole)) + "' is not a threshold grid ('" +
               Quoted(token) + "' is not a plain decimal number); write 0.3, 0.1,0.3 or 0.05:0.60:0.05");
  }
  return *v;
}

std::vector<std::string> SplitKeepingEmpty(std::string_view text, char sep) {
  std::vector<std::string> parts;
  std::string current;
  for (char c : text) {
    if (c == sep) {
      parts.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  parts.push_back(current);
  return parts;
}

template <typename Enum, size_t N, typename NameOf>
std::string NameList(const Enum (&values)[N], NameOf name_of) {
  std::string choices;
  for (Enum v : values) choices += (choices.empty() ? "" : ", ") + std::string(name_of(v));
  return choices;
}

template <typename Enum, size_t N, typename NameOf>
Enum ByName(std::string_view text, std::string_view flag, const Enum (&values)[N], NameOf name_of) {
  for (Enum v : values)
    if (name_of(v) == text) return v;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' is not one of " + NameList(values, name_of));
}

constexpr DeStrategy kAllStrategies[] = {
    DeStrategy::kBest1Bin,       DeStrategy::kRand1Bin, DeStrategy::kCurrentToBest1Bin,
    DeStrategy::kRandToBest1Bin, DeStrategy::kBest2Bin, DeStrategy::kRand2Bin,
    DeStrategy::kBest1Exp,       DeStrategy::kRand1Exp, DeStrategy::kCurrentToBest1Exp,
    DeStrategy::kRandToBest1Exp, DeStrategy::kBest2Exp, DeStrategy::kRand2Exp};
constexpr DeInit kAllInits[] = {DeInit::kLatinHypercube, DeInit::kSobol, DeInit::kRandom};
constexpr DeUpdating kAllUpdatings[] = {DeUpdating::kImmediate, DeUpdating::kDeferred};
constexpr NloptAlgorithm kAllAlgorithms[] = {NloptAlgorithm::kCrs2Lm, NloptAlgorithm::kIsres,
                                             NloptAlgorithm::kDirectL, NloptAlgorithm::kMlslLds};

bool InInterval(double v, double lo, bool lo_open, double hi, bool hi_open) {
  return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
}

}  // namespace

bool IsPlainDecimal(std::string_view text, bool minus_allowed) {
  size_t i = 0;
  if (i < text.size() && text[i] == '-') {
    if (!minus_allowed) return false;
    ++i;
  }
  const auto digits = [&] {
    const size_t from = i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') ++i;
    return i - from;
  };
  size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return false;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '-' || text[i] == '+')) ++i;
    if (digits() == 0) return false;
  }
  return i == text.size();
}

std::optional<double> ParsePlainDecimal(std::string_view text, bool minus_allowed) {
  if (!IsPlainDecimal(text, minus_allowed)) return std::nullopt;
  const std::string copy(text);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(copy.c_str(), &end);
  // Overflow is refused; underflow to a subnormal or zero is the number.
  if (end != copy.c_str() + copy.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::int64_t> ParsePlainInteger(std::string_view text, bool minus_allowed) {
  const size_t digits_from = !text.empty() && text.front() == '-' ? 1 : 0;
  if (digits_from == 1 && !minus_allowed) return std::nullopt;
  if (text.size() == digits_from || text.size() > 20) return std::nullopt;
  for (size_t i = digits_from; i < text.size(); ++i)
    if (text[i] < '0' || text[i] > '9') return std::nullopt;
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> ParseUnsignedInteger(std::string_view text) {
  if (text.empty() || text.size() > 20) return std::nullopt;
  for (char c : text)
    if (c < '0' || c > '9') return std::nullopt;
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

std::string ShortestText(double v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  return std::string(text, end);
}

std::string IntervalText(double lo, bool lo_open, double hi, bool hi_open) {
  std::ostringstream s;
  s << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
  return s.str();
}

std::vector<double> ParseThresholdGrid(std::string_view text, std::string_view flag) {
  constexpr size_t kMaxPoints = 100000;
  const std::string name(flag), whole(text);
  std::vector<double> grid;
  if (text.find(':') != std::string_view::npos) {
    const auto parts = SplitKeepingEmpty(text, ':');
    if (parts.size() != 3) {
      ThrowUsage(name + ": range '" + Quoted(whole) + "' must be start:stop:step, e.g. 0.05:0.60:0.05");
    }
    const double start = GridNumber(parts[0], flag, text);
    const double stop = GridNumber(parts[1], flag, text);
    const double step = GridNumber(parts[2], flag, text);
    if (!(step > 0.0) || !(stop > start)) {
      ThrowUsage(name + ": range '" + Quoted(whole) +
                 "' needs start < stop and step > 0 (for one threshold write it alone, e.g. 0.3)");
    }
    if ((stop - start) / step >= static_cast<double>(kMaxPoints)) {
      ThrowUsage(name + ": range '" + Quoted(whole) + "' has more than 100000 points");
    }
    for (long k = 0;; ++k) {
      const double t = start + static_cast<double>(k) * step;
      if (t > stop + 1e-9) break;
      grid.push_back(RoundTo12(t));
    }
  } else {
    for (const auto& token : SplitKeepingEmpty(text, ',')) grid.push_back(GridNumber(token, flag, text));
    if (grid.size() > kMaxPoints) ThrowUsage(name + ": the list has more than 100000 thresholds");
    for (size_t k = 1; k < grid.size(); ++k) {
      if (!(grid[k] > grid[k - 1])) {
        ThrowUsage(name + ": list '" + Quoted(whole) +
                   "' must be strictly increasing, each threshold once (e.g. 0.1,0.3)");
      }
    }
  }
  for (double t : grid) {
    if (t < 0.0 || t > 1.0) {
      ThrowUsage(name + ": threshold " + std::to_string(t) +
                 " is outside [0, 1]; thresholds select on sigmoid(logit)");
    }
  }
  return grid;
}

Part ParsePart(std::string_view text, std::string_view flag) {
  for (Part p : {Part::kCalib, Part::kTest, Part::kAll})
    if (PartName(p) == text) return p;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' is not a part; use calib, test or all");
}

DeStrategy ParseDeStrategy(std::string_view text, std::string_view flag) {
  return ByName(text, flag, kAllStrategies, DeStrategyName);
}
DeInit ParseDeInit(std::string_view text, std::string_view flag) { return ByName(text, flag, kAllInits, DeInitName); }
DeUpdating ParseDeUpdating(std::string_view text, std::string_view flag) {
  return ByName(text, flag, kAllUpdatings, DeUpdatingName);
}
NloptAlgorithm ParseNloptAlgorithm(std::string_view text, std::string_view flag) {
  return ByName(text, flag, kAllAlgorithms, NloptAlgorithmName);
}
std::string DeStrategyNameList() { return NameList(kAllStrategies, DeStrategyName); }
std::string DeInitNameList() { return NameList(kAllInits, DeInitName); }
std::string DeUpdatingNameList() { return NameList(kAllUpdatings, DeUpdatingName); }
std::string NloptAlgorithmNameList() { return NameList(kAllAlgorithms, NloptAlgorithmName); }

Fitter ParseFitter(std::string_view text, std::string_view flag) {
  for (const auto& [fitter, name] : kFitterNames)
    if (name == text) return fitter;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' is not one of " + FitterNameList());
}

std::string FitterNameList() {
  std::string choices;
  for (const auto& entry : kFitterNames) choices += (choices.empty() ? "" : ", ") + std::string(entry.second);
  return choices;
}

Scope ParseScope(std::string_view text, std::string_view flag) {
  static const Scope kAll[] = {Scope::kGlobal, Scope::kClasswise};
  return ByName(text, flag, kAll, ScopeName);
}

std::string_view McaVariantName(McaVariant v) {
  return v == McaVariant::kDesign ? "design" : "uncertainty-toolbox";
}

McaVariant ParseMcaVariant(std::string_view text, std::string_view flag) {
  static const McaVariant kAll[] = {McaVariant::kDesign, McaVariant::kUncertaintyToolbox};
  return ByName(text, flag, kAll, McaVariantName);
}

ConfidenceLoss ParseConfidenceLoss(std::string_view text, std::string_view flag) {
  static const ConfidenceLoss kAll[] = {ConfidenceLoss::kNll, ConfidenceLoss::kBrier};
  return ByName(text, flag, kAll, ConfidenceLossName);
}

VarianceLoss ParseVarianceLoss(std::string_view text, std::string_view flag) {
  static const VarianceLoss kAll[] = {VarianceLoss::kMca, VarianceLoss::kGaussianNll};
  return ByName(text, flag, kAll, VarianceLossName);
}

FeatureSearch ParseFeatureSearch(std::string_view text, std::string_view flag) {
  if (text == "angle") return FeatureSearch::kAngle;
  if (text == "full") return FeatureSearch::kFull;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' must be angle or full");
}

ClsMethod ParseClsMethodFlag(std::string_view text, std::string_view flag) {
  if (const auto m = ParseClsMethod(text)) return *m;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) +
             "' is not a classification method; use " + maps::MethodNameList<ClsMethod>());
}

RegMethod ParseRegMethodFlag(std::string_view text, std::string_view flag) {
  if (const auto m = ParseRegMethod(text)) return *m;
  ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) +
             "' is not a regression method; use " + maps::MethodNameList<RegMethod>());
}

double ParseReal(std::string_view text, std::string_view flag, double lo, bool lo_open, double hi,
                 bool hi_open) {
  const auto v = ParsePlainDecimal(text, lo < 0.0);
  if (!v || !InInterval(*v, lo, lo_open, hi, hi_open)) {
    ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) + "' must be a number in " +
               IntervalText(lo, lo_open, hi, hi_open));
  }
  return *v;
}

double CheckRealIn(double v, std::string_view name, double lo, bool lo_open, double hi, bool hi_open) {
  if (!std::isfinite(v) || !InInterval(v, lo, lo_open, hi, hi_open)) {
    ThrowUsage(std::string(name) + ": '" + ShortestText(v) + "' must be a number in " +
               IntervalText(lo, lo_open, hi, hi_open));
  }
  return v;
}

std::pair<double, double> ParseMutation(std::string_view text, std::string_view flag) {
  const std::string name(flag), whole(text);
  const auto comma = text.find(',');
  if (comma == std::string_view::npos) {
    const auto f = ParsePlainDecimal(whole, false);
    if (!f || !(*f > 0.0 && *f <= 2.0)) {
      ThrowUsage(name + ": '" + Quoted(whole) + "' must be F in (0, 2] (e.g. 0.8), or lo,hi with 0 <= lo < hi <= 2 (e.g. 0.5,1)");
    }
    return {*f, *f};
  }
  const auto lo = ParsePlainDecimal(whole.substr(0, comma), false);
  const auto hi = ParsePlainDecimal(whole.substr(comma + 1), false);
  if (!lo || !hi || !(*lo >= 0.0 && *hi <= 2.0)) {
    ThrowUsage(name + ": '" + Quoted(whole) + "' must be lo,hi with 0 <= lo < hi <= 2 (e.g. 0.5,1), or F in (0, 2]");
  }
  if (!(*lo < *hi)) {
    ThrowUsage(name + ": '" + Quoted(whole) + "' needs lo < hi for dithering (write the smaller first, or a single F)");
  }
  return {*lo, *hi};
}

std::map<std::string, std::pair<double, double>> ParseBounds(std::string_view text, std::string_view flag) {
  const std::string name(flag);
  std::map<std::string, std::pair<double, double>> out;
  for (const std::string& item : ParseList(text, flag)) {
    const auto eq = item.find('='), colon = item.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == std::string::npos || eq == 0 || colon == std::string::npos) {
      ThrowUsage(name + ": '" + Quoted(item) + "' must be name=lo:hi, e.g. T=0.1:10");
    }
    const std::string key = item.substr(0, eq);
    const auto lo = ParsePlainDecimal(item.substr(eq + 1, colon - eq - 1), true);
    const auto hi = ParsePlainDecimal(item.substr(colon + 1), true);
    if (!lo || !hi) ThrowUsage(name + ": '" + Quoted(item) + "' needs two finite numbers, name=lo:hi");
    if (!(*lo < *hi)) ThrowUsage(name + ": '" + Quoted(item) + "' needs lo < hi");
    if (out.count(key)) ThrowUsage(name + ": '" + Quoted(key) + "' is bounded twice; give each parameter once");
    out[key] = {*lo, *hi};
  }
  return out;
}

std::vector<std::string> ParseList(std::string_view text, std::string_view flag) {
  std::vector<std::string> items;
  std::string current;
  for (char c : std::string(text) + ",") {
    if (c != ',') {
      current += c;
      continue;
    }
    if (current.empty()) {
      ThrowUsage(std::string(flag) + ": '" + Quoted(std::string(text)) +
                 "' has an empty item; write a comma-separated list such as a,b");
    }
    for (const auto& seen : items)
      if (seen == current) ThrowUsage(std::string(flag) + ": '" + Quoted(current) + "' is listed twice");
    items.push_back(current);
    current.clear();
  }
  return items;
}

}  // namespace calib
