#include "calib/math.hpp"

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/policies/policy.hpp>
#include <limits>

namespace calib::math {
namespace {
namespace bmp = boost::math::policies;
// The one policy of the project: no promotion of double to long double, and
// domain errors reported as exceptions (callers never pass such arguments).
using Policy = bmp::policy<bmp::promote_double<false>, bmp::promote_float<false>>;
}  // namespace

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

double NormalQuantile(double p) {
  if (p <= 0.0) return -std::numeric_limits<double>::infinity();
  if (p >= 1.0) return std::numeric_limits<double>::infinity();
  return boost::math::quantile(boost::math::normal_distribution<double, Policy>(), p);
}

double ChiSquareCdf(double x, double dof) {
  if (!(x > 0.0)) return 0.0;
  if (std::isinf(x)) return 1.0;
  return boost::math::cdf(boost::math::chi_squared_distribution<double, Policy>(dof), x);
}

}  // namespace calib::math
