// libFuzzer harness: the threshold grid and part parsers (--thresholds,
// --part). Input is either refused with a usage Error, or gives values that
// the documented contract allows: finite thresholds in [0, 1], at most
// kMaxGridPoints of them so that a flag cannot exhaust memory.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "calib/error.hpp"
#include "calib/grid.hpp"
#include "options/flag_text.hpp"
#include "calib/split.hpp"

namespace {
constexpr std::size_t kMaxGridPoints = 1 << 20;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto grid = calib::ParseThresholdGrid(text, "--thresholds");
    if (grid.size() > kMaxGridPoints) __builtin_trap();
    for (double t : grid) {
      if (!std::isfinite(t) || t < 0 || t > 1) __builtin_trap();
    }
  } catch (const calib::Error& e) {
    if (e.code() != calib::ErrorCode::kUsage) __builtin_trap();
  }
  try {
    calib::ParsePart(text, "--part");
  } catch (const calib::Error& e) {
    if (e.code() != calib::ErrorCode::kUsage) __builtin_trap();
  }
  return 0;
}
