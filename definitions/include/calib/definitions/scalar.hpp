// The scalar building blocks of every calibrator map (DESIGN sections 4-6):
// the logistic function, the density gain phi, the clipped losses, the
// variance floor, the density standardisation and the table lookups.
//
// Header-only C++17, standard library only. Each function is a template on
// the value type, so that one text serves double, Ceres Jets and SIMD batch
// types. Conditions go through Select(condition, if_true, if_false) rather
// than `if`, so that a SIMD type turns the branch into a blend: a type whose
// comparisons do not yield bool specialises SelectOps for itself.
//
// These texts are copied verbatim (between the markers) into every header
// that `calib export --format c-header` writes: keep them free of anything
// but the standard library.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace calib::maps {

// calib-definitions-begin
// Select(c, a, b) is c ? a : b. Both arguments are evaluated, as a SIMD blend
// evaluates both lanes; the primary template serves types whose comparisons
// give bool (double, float, Ceres Jets).
template <typename Condition, typename T>
struct SelectOps {
  static T Do(const Condition& c, const T& a, const T& b) { return c ? a : b; }
};
template <typename Condition, typename T>
inline T Select(const Condition& c, const T& a, const T& b) {
  return SelectOps<Condition, T>::Do(c, a, b);
}

// The logistic function, numerically stable for any argument and with a
// finite automatic derivative: with e = exp(-|u|), 1 / (1 + e) for u >= 0 and
// e / (1 + e) below (the same bits as computing exp(-u) or exp(u) on each side).
template <typename T>
inline T SigmoidOfExp(const T& u, const T& e);

template <typename T>
inline T Sigmoid(const T& u) {
  using std::abs;
  using std::exp;
  return SigmoidOfExp(u, T(exp(-abs(u))));
}

// Sigmoid(u) given e = exp(-|u|): a pass that needs the NLL too
// (NllOfLogitOfExp) computes the exponential once, to the same bits.
template <typename T>
inline T SigmoidOfExp(const T& u, const T& e) {
  return Select(u >= 0.0, T(1.0 / (1.0 + e)), T(e / (1.0 + e)));
}

// phi_gamma(x) = 1 + gamma tanh(x), the density modulation (DESIGN section 6),
// its derivative gamma (1 - tanh(x)^2) and its second derivative
// -2 gamma tanh(x) (1 - tanh(x)^2), from x or from t = tanh(x) (a map's
// derivatives compute the tanh once).
template <typename T>
inline T PhiOfTanh(double gamma, const T& t) {
  return 1.0 + gamma * t;
}
template <typename T>
inline T PhiPrimeOfTanh(double gamma, const T& t) {
  return gamma * (1.0 - t * t);
}
template <typename T>
inline T PhiSecondOfTanh(double gamma, const T& t) {
  return -2.0 * gamma * t * (1.0 - t * t);
}
template <typename T>
inline T Phi(double gamma, const T& x) {
  using std::tanh;
  return PhiOfTanh(gamma, T(tanh(x)));
}
template <typename T>
inline T PhiPrime(double gamma, const T& x) {
  using std::tanh;
  return PhiPrimeOfTanh(gamma, T(tanh(x)));
}

// The gains phi_gamma admits: gamma in [0, 1), so that phi stays positive.
// This is the one statement of gamma's range: the fit settings' table
// (fitters/fit_settings.hpp, whence the command line, the sweep, Python and
// the fit options' IsValid) and the artefact reader take it from here.
inline constexpr double kGainLowest = 0.0;       // included
inline constexpr double kGainUpperLimit = 1.0;  // excluded
inline constexpr const char* kGainRangeText = "[0, 1)";
inline constexpr bool IsAdmissibleGain(double gamma) {
  return gamma >= kGainLowest && gamma < kGainUpperLimit;
}

// Probabilities are clipped here before a logarithm (DESIGN section 5).
inline constexpr double kProbabilityClip = 1e-6;

template <typename T>
inline T ClipProbability(const T& p, double clip = kProbabilityClip) {
  return Select(p < clip, T(clip), Select(p > 1.0 - clip, T(1.0 - clip), p));
}

// NLL of a confidence s against outcome y in {0, 1}, s clipped first: the
// metric of DESIGN section 5 and the objective of the non-smooth maps.
template <typename T>
inline T ClippedNll(const T& s, double y, double clip = kProbabilityClip) {
  using std::log;
  using std::log1p;
  const T c = ClipProbability(s, clip);
  return y > 0.5 ? T(-log(c)) : T(-log1p(-c));
}

// Brier score of a clipped confidence.
template <typename T>
inline T ClippedBrier(const T& s, double y, double clip = kProbabilityClip) {
  const T c = ClipProbability(s, clip);
  return (c - y) * (c - y);
}

// NLL of a calibrated logit m against y in softplus form, exact and smooth
// everywhere (no clipping): softplus(m) - y m = max(m, 0) + log1p(exp(-|m|)) - y m.
// y is a double, or of m's type when a SIMD batch carries several rows.
template <typename T, typename Y>
inline T NllOfLogitOfExp(const T& m, const Y& y, const T& e);

template <typename T, typename Y>
inline T NllOfLogit(const T& m, const Y& y) {
  using std::abs;
  using std::exp;
  return NllOfLogitOfExp(m, y, T(exp(-abs(m))));
}

// NllOfLogit given e = exp(-|m|).
template <typename T, typename Y>
inline T NllOfLogitOfExp(const T& m, const Y& y, const T& e) {
  using std::log1p;
  const T positive_part = Select(m > 0.0, m, T(0.0));
  return positive_part + log1p(e) - y * m;
}

// Brier score of the confidence sigmoid(m).
template <typename T, typename Y>
inline T BrierOfLogit(const T& m, const Y& y) {
  const T s = Sigmoid(m);
  return (s - y) * (s - y);
}

// Calibrated variances (and concentrations) are floored here so that they
// stay strictly positive (only Depth's affine law reaches it). NaN stays NaN.
inline constexpr double kMinCalibratedVariance = 1e-12;

template <typename T>
inline T FloorVariance(const T& w) {
  return Select(w < kMinCalibratedVariance, T(kMinCalibratedVariance), w);
}

// z = (density - mu) / sigma: the density deviation standardised with a
// class's calibration statistics (DESIGN section 4). The statistics are
// doubles, or of the density's type where a graph gathers them by class.
template <typename T, typename S = double>
inline T StandardisedDensity(const T& density, const S& mu, const S& sigma) {
  return (density - mu) / sigma;
}

// The linear interpolation at v between knots (x0, y0) and (x1, y1), x0 <= v
// <= x1; the right-hand value y1 where the knots coincide. Interpolate's
// segment, also instantiated on the ONNX exporter's graph values.
template <typename T>
inline T InterpolateBetween(const T& x0, const T& x1, const T& y0, const T& y1, const T& v) {
  return Select(x1 == x0, y1, T(y0 + (v - x0) * (y1 - y0) / (x1 - x0)));
}

// Linear interpolation through the knots (x, y), clipped to the end values;
// x non-decreasing, n >= 1. Repeated x take the right-hand value. NaN gives NaN.
inline double Interpolate(const double* x, const double* y, std::size_t n, double v) noexcept {
  if (std::isnan(v)) return v;
  if (v <= x[0]) return y[0];
  if (v >= x[n - 1]) return y[n - 1];
  const auto k = static_cast<std::size_t>(std::upper_bound(x, x + n, v) - x);
  return InterpolateBetween(x[k - 1], x[k], y[k - 1], y[k], v);
}

// The value of the bin holding p: bin b holds the p with exactly b inner
// edges <= p; `values` has num_edges + 1 entries. NaN gives NaN.
inline double BinValue(const double* edges, std::size_t num_edges, const double* values,
                       double p) noexcept {
  if (std::isnan(p)) return p;
  const auto b = static_cast<std::size_t>(std::upper_bound(edges, edges + num_edges, p) - edges);
  return values[b];
}
// calib-definitions-end

// Per-detection Gaussian NLL of a residual r under calibrated output w (the
// regression fits' "gaussian-nll" objective; not part of an exported map):
// 0.5 log(2 pi w) + 0.5 r^2 / w for a variance, 0.5 log(2 pi / w) + 0.5 w r^2
// for a concentration (yaw). r is a double or of w's type.
template <typename T, typename R>
inline T GaussianNllOf(const T& w, const R& residual, bool yaw) {
  using std::log;
  constexpr double kHalfLog2Pi = 0.91893853320467274178;
  if (yaw) return kHalfLog2Pi - 0.5 * log(w) + 0.5 * w * residual * residual;
  return kHalfLog2Pi + 0.5 * log(w) + 0.5 * residual * residual / w;
}

}  // namespace calib::maps
