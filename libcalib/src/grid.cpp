#include "calib/grid.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "calib/error.hpp"

namespace calib {
namespace {

double RoundTo12(double v) { return std::round(v * 1e12) / 1e12; }

double ParseNumber(const std::string& token, std::string_view flag,
                   std::string_view whole) {
  const char* begin = token.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (token.empty() || end != begin + token.size() || errno != 0 || !std::isfinite(v)) {
    ThrowUsage(std::string(flag) + ": '" + std::string(whole) + "' is not a threshold grid ('" +
               token + "' is not a number); write 0.3, 0.1,0.3 or 0.05:0.60:0.05");
  }
  return v;
}

std::vector<std::string> Split(std::string_view text, char sep) {
  std::vector<std::string> parts;
  std::string current;
  for (char c : text) {
    if (c == sep) {
      parts.push_back(current);
      current.clear();
    } else if (c != ' ') {
      current += c;
    }
  }
  parts.push_back(current);
  return parts;
}

}  // namespace

std::vector<double> DefaultThresholds() {
  std::vector<double> grid;
  for (int k = 1; k <= 12; ++k) grid.push_back(RoundTo12(0.05 * k));
  return grid;
}

std::vector<double> ParseThresholdGrid(std::string_view text, std::string_view flag) {
  std::vector<double> grid;
  if (text.find(':') != std::string_view::npos) {
    const auto parts = Split(text, ':');
    if (parts.size() != 3) {
      ThrowUsage(std::string(flag) + ": range '" + std::string(text) +
                 "' must be start:stop:step, e.g. 0.05:0.60:0.05");
    }
    const double start = ParseNumber(parts[0], flag, text);
    const double stop = ParseNumber(parts[1], flag, text);
    const double step = ParseNumber(parts[2], flag, text);
    if (!(step > 0.0) || stop < start) {
      ThrowUsage(std::string(flag) + ": range '" + std::string(text) +
                 "' needs step > 0 and stop >= start");
    }
    for (long k = 0;; ++k) {
      const double t = start + static_cast<double>(k) * step;
      if (t > stop + 1e-9) break;
      grid.push_back(RoundTo12(t));
      if (grid.size() > 100000) ThrowUsage(std::string(flag) + ": range has too many points");
    }
  } else {
    for (const auto& token : Split(text, ',')) grid.push_back(ParseNumber(token, flag, text));
  }
  for (double t : grid) {
    if (t < 0.0 || t > 1.0) {
      ThrowUsage(std::string(flag) + ": threshold " + std::to_string(t) +
                 " is outside [0, 1]; thresholds select on sigmoid(logit)");
    }
  }
  return grid;
}

}  // namespace calib
