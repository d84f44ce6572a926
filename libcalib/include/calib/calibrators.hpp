// The calibrators of DESIGN section 6 as libcalib uses them: their maps and
// traits come from calib/definitions/maps.hpp (the one definition); here are
// the closed-form fits (PAVA, equal-mass binning) and short names for the
// traits that fitters, io and apps ask for.
#pragma once

#include <cstdint>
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

// Buffers of the isotonic fits, reused from one fit to the next so that a
// search that refits thousands of times allocates nothing after the first
// (one workspace per thread). Its contents are private to calibrators.cpp.
struct IsotonicWorkspace {
  std::vector<std::uint64_t> keys, keys_tmp;
  std::vector<std::uint32_t> digit_counts;
  std::vector<std::uint32_t> order, order_tmp;
  std::vector<double> sorted_x, sorted_y;
  std::vector<double> group_x;
  std::vector<std::uint32_t> group_start, inexact_groups;
  struct Block {
    double value, weight, sum;
    size_t length;  // in groups
  };
  std::vector<Block> blocks;
};

// The permutation that sorts x ascending, ties in their input order, by a
// least-significant-digit radix sort of the values' bit patterns (-0 as +0;
// no NaN). x.size() < 2^32.
void SortOrder(std::span<const double> x, IsotonicWorkspace* w);  // into w->order

// FitIsotonic into a reused workspace (the same map, bit for bit).
IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y, IsotonicWorkspace* w);

// Per-detection loss of a confidence s against an outcome y in {0, 1}.
using ConfidenceLossFunction = double (*)(double s, double y);

// sum_i loss(m.Predict(x_i), y_i) of the map m = FitIsotonic(x, y), for y in
// {0, 1} (any nonzero y counts as 1), without building m: the prediction at each x_i is its pooled
// block's value (one loss per block and outcome instead of one per row), and
// the rare rows that joined a tie group from above (within 1e-15) and sit at
// the top of a block are interpolated towards the next block as m.Predict
// does. Equal to the per-row sum up to the order of the additions.
double IsotonicInSampleLoss(std::span<const double> x, std::span<const double> y,
                            ConfidenceLossFunction loss, IsotonicWorkspace* w);

// Histogram binning with equal-mass bins: inner edge k (k = 1..B-1) is the
// confidence at sorted position ceil(k n / B), the first member of bin k; the
// value of a bin is its mean outcome (an empty bin, possible with tied
// confidences, takes the value of the nearest non-empty bin below it, or
// above it for the first). Requires n >= 1, bins >= 1.
HistogramMap FitHistogram(std::span<const double> p, std::span<const double> y, int bins);

}  // namespace calib
