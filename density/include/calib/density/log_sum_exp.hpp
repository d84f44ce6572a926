// log(sum_k exp(v_k)) as scipy.special.logsumexp computes it: the maximum,
// then the sum of exp(v_k - max) in order; -inf when every value is -inf.
#pragma once

#include <cmath>
#include <limits>

namespace calib::density {

// `value(k)` gives v_k for k in [0, count).
template <typename Value>
double LogSumExpOf(long count, Value value) {
  double top = -std::numeric_limits<double>::infinity();
  for (long k = 0; k < count; ++k) top = std::max(top, value(k));
  if (!std::isfinite(top)) return top;
  double sum = 0;
  for (long k = 0; k < count; ++k) sum += std::exp(value(k) - top);
  return std::log(sum) + top;
}

}  // namespace calib::density
