// numpy's and Python's arithmetic where the nuScenes devkit's figures depend
// on it, so that calib's detection metrics equal the devkit's: np.interp
// (its search and its arithmetic), np.linspace(0, 1, 101), Python's float
// modulo and the devkit's NaN-aware cumulative mean.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

namespace calib::numpy {

// np.interp(x, xp, fp, left, right) for non-decreasing xp (ties allowed):
// with j the last index where xp[j] <= x, fp[j] where xp[j] == x or j is the
// last index, else the linear interpolation between j and j + 1 in numpy's
// form (slope * (x - xp[j]) + fp[j], and from the right end where that is
// NaN). x below xp[0] gives `left`, above xp.back() `right`.
inline double InterpOne(double x, const double* xp, const double* fp, std::ptrdiff_t n,
                        double left, double right) {
  if (std::isnan(x)) return x;
  if (n == 1) return x < xp[0] ? left : (x > xp[0] ? right : fp[0]);
  if (x > xp[n - 1]) return right;
  if (x < xp[0]) return left;
  // last j with xp[j] <= x (numpy's binary_search_with_guess finds the same)
  std::ptrdiff_t lo = 0, hi = n;  // first index with xp > x lies in (lo, hi]
  while (lo < hi) {
    const std::ptrdiff_t mid = lo + (hi - lo) / 2;
    if (x >= xp[mid]) lo = mid + 1; else hi = mid;
  }
  const std::ptrdiff_t j = lo - 1;
  if (j == n - 1 || xp[j] == x) return fp[j];
  const double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
  double r = slope * (x - xp[j]) + fp[j];
  if (std::isnan(r)) {
    r = slope * (x - xp[j + 1]) + fp[j + 1];
    if (std::isnan(r) && fp[j] == fp[j + 1]) r = fp[j];
  }
  return r;
}

inline std::vector<double> Interp(const std::vector<double>& x, const std::vector<double>& xp,
                                  const std::vector<double>& fp, double left, double right) {
  std::vector<double> out(x.size());
  const auto n = static_cast<std::ptrdiff_t>(xp.size());
  for (size_t i = 0; i < x.size(); ++i) out[i] = InterpOne(x[i], xp.data(), fp.data(), n, left, right);
  return out;
}

// np.linspace(0, 1, n): k * step with step = 1 / (n - 1), the last exactly 1.
inline std::vector<double> Linspace01(int n) {
  std::vector<double> out(static_cast<size_t>(n));
  const double step = 1.0 / (n - 1);
  for (int k = 0; k < n; ++k) out[static_cast<size_t>(k)] = k * step + 0.0;
  out.back() = 1.0;
  return out;
}

// Python's a % b for floats: the sign of b.
inline double PythonMod(double a, double b) {
  double m = std::fmod(a, b);
  if (m != 0) {
    if ((b < 0) != (m < 0)) m += b;
  } else {
    m = std::copysign(0.0, b);
  }
  return m;
}

// The devkit's cummean: the running mean of the non-NaN values (0 before the
// first), or all ones when every value is NaN.
inline std::vector<double> CumMean(const std::vector<double>& x) {
  std::vector<double> out(x.size());
  double sum = 0;
  long count = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isnan(x[i])) {
      sum += x[i];
      ++count;
    }
    out[i] = count != 0 ? sum / static_cast<double>(count) : 0.0;
  }
  if (count == 0) out.assign(x.size(), 1.0);
  return out;
}

// np.mean of a non-empty range.
inline double Mean(const double* begin, const double* end) {
  double sum = 0;
  for (const double* p = begin; p != end; ++p) sum += *p;
  return sum / static_cast<double>(end - begin);
}

}  // namespace calib::numpy
