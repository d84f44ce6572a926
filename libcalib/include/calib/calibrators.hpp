// Confidence calibrators of DESIGN section 6 and the maps they apply.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace calib {

enum class ClsMethod { kTS, kPS, kIR, kHB, kDATS, kDAPS, kDAIR };
inline constexpr ClsMethod kAllClsMethods[] = {ClsMethod::kTS,   ClsMethod::kPS,
                                               ClsMethod::kIR,   ClsMethod::kHB,
                                               ClsMethod::kDATS, ClsMethod::kDAPS,
                                               ClsMethod::kDAIR};

// "TS", "PS", "IR", "HB", "DA-TS", "DA-PS", "DA-IR".
std::string_view ClsMethodName(ClsMethod m);
// Accepts the names above, case-insensitively, with or without the dash.
std::optional<ClsMethod> ParseClsMethod(std::string_view text);
bool IsDensityAware(ClsMethod m);
// TS, PS, DA-TS, DA-PS: smooth in their parameters, fitted by any route.
bool IsParametric(ClsMethod m);
// Parameter names in storage order (empty for IR and HB).
const std::vector<std::string>& ParameterNames(ClsMethod m);

// Isotonic map with scikit-learn's IsotonicRegression(out_of_bounds="clip",
// y_min=0, y_max=1) semantics: ties in x pooled (mean of y), pool adjacent
// violators, linear interpolation between the fitted points, inputs clipped
// to [min x, max x].
struct IsotonicMap {
  std::vector<double> x, y;
  double Predict(double v) const;
};
// Requires x.size() == y.size() >= 1.
IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y);

// Histogram binning with equal-mass bins: `edges` are the B - 1 inner bin
// edges (a value v falls in bin #edges <= v), `values` the mean outcome per
// bin (an empty bin, possible with tied confidences, takes the value of the
// nearest non-empty bin below it, or above it for the first).
struct HistogramMap {
  std::vector<double> edges, values;
  double Predict(double p) const;
};
// Inner edge k (k = 1..B-1) is the confidence at sorted position
// ceil(k n / B) - the first member of bin k. Requires n >= 1, bins >= 1.
HistogramMap FitHistogram(std::span<const double> p, std::span<const double> y, int bins);

// One fitted parameter set: what a calibrator needs at run time.
struct ClassificationCalibrator {
  ClsMethod method = ClsMethod::kTS;
  double gamma = 0.2;
  std::vector<double> params;  // ParameterNames(method) order
  IsotonicMap isotonic;        // IR and DA-IR
  HistogramMap histogram;      // HB

  // Calibrated confidence of a detection with logit `l` and standardised
  // density deviation `z` (ignored by the density-free methods).
  double Apply(double l, double z) const;
};

// u = w_s p + w_d z + b, the DA-IR input.
inline double DaIrFeature(const double* params, double p, double z) {
  return params[0] * p + params[1] * z + params[2];
}

}  // namespace calib
