// The calibrators of DESIGN section 6 as libcalib uses them: their maps and
// traits come from calib/definitions/maps.hpp (the one definition); here are
// the closed-form fits (PAVA, equal-mass binning) and short names for the
// traits that fitters, io and apps ask for.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/definitions/artefact_model.hpp"
#include "calib/definitions/maps.hpp"

namespace calib {

inline constexpr auto kAllClsMethods = maps::AllMethods<ClsMethod>();
inline constexpr auto kAllRegMethods = maps::AllMethods<RegMethod>();

// The method's name as written in artefacts and flags ("TS", "DA-PS", ...).
template <typename Method>
std::string_view MethodName(Method m) {
  return maps::TraitsOf(m).name;
}
inline std::string_view ClsMethodName(ClsMethod m) { return MethodName(m); }
inline std::string_view RegMethodName(RegMethod m) { return MethodName(m); }
// Accepts the names, case-insensitively, with or without the dash.
inline std::optional<ClsMethod> ParseClsMethod(std::string_view text) {
  return maps::FindMethod<ClsMethod>(text);
}
inline std::optional<RegMethod> ParseRegMethod(std::string_view text) {
  return maps::FindMethod<RegMethod>(text);
}
template <typename Method>
bool IsDensityAware(Method m) {
  return maps::TraitsOf(m).density_aware;
}
// Smooth in its parameters: fitted by any route, Ceres included.
template <typename Method>
bool IsSmooth(Method m) {
  return maps::TraitsOf(m).kind == maps::FitKind::kSmooth;
}
inline bool IsParametric(ClsMethod m) { return IsSmooth(m); }
// Parameter names in storage order (empty for IR and HB).
template <typename Method>
std::vector<std::string> ParameterNames(Method m) {
  const maps::MethodTraits& t = maps::TraitsOf(m);
  std::vector<std::string> out;
  for (int j = 0; j < t.num_params; ++j) out.emplace_back(t.params[static_cast<size_t>(j)].name);
  return out;
}

// Isotonic map with scikit-learn's IsotonicRegression(out_of_bounds="clip",
// y_min=0, y_max=1) semantics: ties in x pooled (mean of y), pool adjacent
// violators, linear interpolation between the fitted points, inputs clipped
// to [min x, max x]. Requires x.size() == y.size() >= 1.
IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y);

// Histogram binning with equal-mass bins: inner edge k (k = 1..B-1) is the
// confidence at sorted position ceil(k n / B), the first member of bin k; the
// value of a bin is its mean outcome (an empty bin, possible with tied
// confidences, takes the value of the nearest non-empty bin below it, or
// above it for the first). Requires n >= 1, bins >= 1.
HistogramMap FitHistogram(std::span<const double> p, std::span<const double> y, int bins);

}  // namespace calib
