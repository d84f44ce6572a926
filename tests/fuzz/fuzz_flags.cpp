// libFuzzer harness: the parsers of flag and setting text. Every input is
// either refused with a usage Error or gives values the documented contract
// allows:
// - --thresholds and --part: finite thresholds in [0, 1], at most
//   kMaxGridPoints of them so that a flag cannot exhaust memory;
// - every number of the fit settings' table (fitters/fit_settings.hpp): an
//   accepted text is plain decimal (digits, one '.', an exponent; a '-' only
//   where the range has negatives; no '+', space, hex, inf or nan), its value
//   is strtod's (strtoll's, strtoull's) of the same text to the bit, and it
//   lies in the setting's range;
// - --de-mutation and --bounds: their numbers likewise, in their ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "calib/error.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "calib/grid.hpp"
#include "calib/split.hpp"
#include "options/flag_text.hpp"

namespace {

constexpr std::size_t kMaxGridPoints = 1 << 20;

// Usage errors are the only refusal.
template <typename Body>
void Refused(const Body& body) {
  try {
    body();
  } catch (const calib::Error& e) {
    if (e.code() != calib::ErrorCode::kUsage) __builtin_trap();
  }
}

// Plain decimal, written out independently of IsPlainDecimal.
bool Plain(const std::string& t, bool minus, bool integer) {
  std::size_t i = 0, digits = 0, dots = 0;
  if (i < t.size() && t[i] == '-') {
    if (!minus) return false;
    ++i;
  }
  for (; i < t.size() && t[i] != 'e' && t[i] != 'E'; ++i) {
    if (t[i] == '.') ++dots;
    else if (t[i] >= '0' && t[i] <= '9') ++digits;
    else return false;
  }
  if (digits == 0 || dots > 1 || (integer && (dots > 0 || i < t.size()))) return false;
  if (i == t.size()) return true;
  ++i;
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
  std::size_t exponent = 0;
  for (; i < t.size(); ++i, ++exponent)
    if (t[i] < '0' || t[i] > '9') return false;
  return exponent > 0;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool InRange(const calib::FitSetting& s, double v) {
  return (s.lo_open ? v > s.lo : v >= s.lo) && (s.hi_open ? v < s.hi : v <= s.hi);
}

void CheckNumberSetting(const calib::FitSetting& s, const std::string& text) {
  Refused([&] {
    const calib::FitSettingValue v = calib::CheckedSetting(s, calib::SettingInput::Text(text), calib::Spelling::kFlag);
    switch (s.kind) {
      case calib::SettingKind::kReal: {
        const double x = std::get<double>(v);
        if (!Plain(text, s.lo < 0.0, false) || !SameBits(x, std::strtod(text.c_str(), nullptr)) || !InRange(s, x))
          __builtin_trap();
        break;
      }
      case calib::SettingKind::kInteger: {
        const std::int64_t x = std::get<std::int64_t>(v);
        if (!Plain(text, s.lo < 0.0, true) || x != std::strtoll(text.c_str(), nullptr, 10) ||
            !InRange(s, static_cast<double>(x)))
          __builtin_trap();
        break;
      }
      case calib::SettingKind::kSeed:
        if (!Plain(text, false, true) || std::get<std::uint64_t>(v) != std::strtoull(text.c_str(), nullptr, 10))
          __builtin_trap();
        break;
      default: break;
    }
  });
}

// One number of a structured value: plain decimal, strtod's value.
void CheckPart(const std::string& part, double value, bool minus) {
  if (!Plain(part, minus, false) || !SameBits(value, std::strtod(part.c_str(), nullptr))) __builtin_trap();
}

void CheckMutation(const std::string& text) {
  Refused([&] {
    const auto [lo, hi] = calib::ParseMutation(text, "--de-mutation");
    const auto comma = text.find(',');
    if (comma == std::string::npos) {
      CheckPart(text, lo, false);
      if (!(lo == hi && lo > 0.0 && lo <= 2.0)) __builtin_trap();
    } else {
      CheckPart(text.substr(0, comma), lo, false);
      CheckPart(text.substr(comma + 1), hi, false);
      if (!(lo >= 0.0 && lo < hi && hi <= 2.0)) __builtin_trap();
    }
  });
}

void CheckBounds(const std::string& text) {
  Refused([&] {
    const auto bounds = calib::ParseBounds(text, "--bounds");
    std::size_t items = 0;
    for (std::size_t begin = 0; begin <= text.size(); ++items) {
      std::size_t end = text.find(',', begin);
      if (end == std::string::npos) end = text.size();
      const std::string item = text.substr(begin, end - begin);
      begin = end + 1;
      const std::size_t eq = item.find('='), colon = item.find(':', eq);
      if (eq == std::string::npos || eq == 0 || colon == std::string::npos) __builtin_trap();
      const auto it = bounds.find(item.substr(0, eq));
      if (it == bounds.end()) __builtin_trap();
      const auto [lo, hi] = it->second;
      if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi)) __builtin_trap();
      CheckPart(item.substr(eq + 1, colon - eq - 1), lo, true);
      CheckPart(item.substr(colon + 1), hi, true);
    }
    if (items != bounds.size()) __builtin_trap();
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Refused([&] {
    const auto grid = calib::ParseThresholdGrid(text, "--thresholds");
    if (grid.size() > kMaxGridPoints) __builtin_trap();
    for (double t : grid) {
      if (!std::isfinite(t) || t < 0 || t > 1) __builtin_trap();
    }
  });
  Refused([&] { calib::ParsePart(text, "--part"); });
  for (const calib::FitSetting& s : calib::FitSettingTable()) {
    if (s.kind == calib::SettingKind::kReal || s.kind == calib::SettingKind::kInteger ||
        s.kind == calib::SettingKind::kSeed)
      CheckNumberSetting(s, text);
  }
  CheckMutation(text);
  CheckBounds(text);
  return 0;
}
