// libFuzzer harness: calib's artefact reader (DESIGN section 8) on any text.
// Text that is not JSON at all is skipped; everything else must either load
// or be refused with invalid data. Any other exception escapes and is a
// finding. An artefact that loads must hold what the reader documents
// (definitions/artefact_reader.hpp, docs/robustness.md): thresholds in
// [0, 1], an admissible gain, and every parameter of every set finite,
// within its domain and within the bounds its fit searched (the record's
// settings.bounds for classification, else the method's; regression bounds
// that scale with the data by sign), give or take 1e-12 of the interval.
// The bounds are worked out here from the documented rule, not by the
// reader's code.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"

namespace {

using calib::maps::BoundScale;
using calib::maps::Domain;
using calib::maps::MethodTraits;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Interval {
  double lo, hi;
};

// The documented limits of each parameter of `t`, with the recorded search
// bounds ("T=0.05:20,s_T=-10:10") in place of the method's.
std::vector<Interval> Limits(const MethodTraits& t, const std::string& bounds) {
  std::vector<Interval> out;
  for (int j = 0; j < t.num_params; ++j) {
    const auto& p = t.params[static_cast<std::size_t>(j)];
    if (p.scale == BoundScale::kFixed) {
      out.push_back({p.lower, p.upper});
    } else {
      out.push_back({p.lower < 0.0 ? -kInf : 0.0, p.upper > 0.0 ? kInf : 0.0});
    }
  }
  std::size_t begin = 0;
  while (begin < bounds.size()) {
    std::size_t end = bounds.find(',', begin);
    if (end == std::string::npos) end = bounds.size();
    const std::string item = bounds.substr(begin, end - begin);
    begin = end + 1;
    const std::size_t eq = item.find('='), colon = item.find(':', eq);
    if (eq == std::string::npos || colon == std::string::npos) __builtin_trap();  // accepted, so well-formed
    for (int j = 0; j < t.num_params; ++j) {
      if (item.substr(0, eq) != t.params[static_cast<std::size_t>(j)].name) continue;
      out[static_cast<std::size_t>(j)] = {std::strtod(item.substr(eq + 1, colon - eq - 1).c_str(), nullptr),
                                          std::strtod(item.substr(colon + 1).c_str(), nullptr)};
    }
  }
  return out;
}

void CheckParameters(const std::vector<double>& params, const MethodTraits& t, const std::vector<Interval>& limits) {
  if (params.size() != static_cast<std::size_t>(t.num_params)) __builtin_trap();
  for (std::size_t j = 0; j < params.size(); ++j) {
    const double v = params[j];
    const auto& p = t.params[j];
    if (!std::isfinite(v)) __builtin_trap();
    if (p.domain == Domain::kPositive && !(v > 0.0)) __builtin_trap();
    if (p.domain == Domain::kNonNegative && !(v >= 0.0)) __builtin_trap();
    const Interval l = limits[j];
    const double slack = std::isfinite(l.hi - l.lo) ? 1e-12 * (l.hi - l.lo) : 0.0;
    if (!(v >= l.lo - slack && v <= l.hi + slack)) __builtin_trap();
  }
}

void CheckSet(const calib::ParameterSet& set, const MethodTraits& t, const std::vector<Interval>& limits) {
  if (const auto* c = std::get_if<calib::ClassificationCalibrator>(&set)) {
    CheckParameters(c->params, t, limits);
    return;
  }
  for (const auto& output : std::get<calib::RegressionCalibrator>(set).params) CheckParameters(output, t, limits);
}

void CheckLoaded(const calib::Artefact& a) {
  if (!calib::maps::IsAdmissibleGain(a.gamma)) __builtin_trap();
  const MethodTraits& t = a.traits();
  for (const calib::ThresholdFit& f : a.fits) {
    if (!(f.threshold >= 0.0 && f.threshold <= 1.0)) __builtin_trap();
    std::string bounds;
    const auto it = f.fit.settings.find("bounds");
    if (a.task() == calib::Task::kClassification && it != f.fit.settings.end())
      bounds = std::get<std::string>(it->second);
    const std::vector<Interval> limits = Limits(t, bounds);
    CheckSet(f.global, t, limits);
    for (const calib::ClassFit& c : f.classes) CheckSet(c.set, t, limits);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  try {
    CheckLoaded(calib::io::ArtefactFromJson(j, "fuzz"));
  } catch (const calib::Error& e) {
    if (e.code() != calib::ErrorCode::kInvalidData) __builtin_trap();
  }
  return 0;
}
