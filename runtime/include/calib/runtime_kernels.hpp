// The per-detection arithmetic of calib's maps, shared by calib/runtime.hpp
// and, copied verbatim between the markers below, by every header that
// `calib export --format c-header` writes, so that there is one text of the
// formulas outside libcalib. Header-only C++17, standard library only.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace calib::runtime::detail {

// calib-export-kernels-begin
// The numerically stable logistic function, as libcalib computes it.
inline double Sigmoid(double logit) noexcept {
  if (logit >= 0.0) return 1.0 / (1.0 + std::exp(-logit));
  const double e = std::exp(logit);
  return e / (1.0 + e);
}

// phi_gamma(x) = 1 + gamma tanh(x).
inline double Phi(double gamma, double x) noexcept { return 1.0 + gamma * std::tanh(x); }

// Linear interpolation through (x, y), clipped to the end values; x
// non-decreasing, n >= 1. Repeated x take the right-hand value.
inline double Interpolate(const double* x, const double* y, std::size_t n, double v) noexcept {
  if (std::isnan(v)) return v;
  if (v <= x[0]) return y[0];
  if (v >= x[n - 1]) return y[n - 1];
  const auto k = static_cast<std::size_t>(std::upper_bound(x, x + n, v) - x);
  const double x0 = x[k - 1], x1 = x[k];
  if (x1 == x0) return y[k];
  return y[k - 1] + (v - x0) * (y[k] - y[k - 1]) / (x1 - x0);
}

// The value of the bin holding p: bin b holds the p with exactly b inner edges <= p.
inline double BinValue(const double* edges, std::size_t num_edges, const double* values,
                       double p) noexcept {
  if (std::isnan(p)) return p;
  const auto b = static_cast<std::size_t>(std::upper_bound(edges, edges + num_edges, p) - edges);
  return values[b];
}
// calib-export-kernels-end

}  // namespace calib::runtime::detail
