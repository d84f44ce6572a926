#include "calib/objectives/density_order.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace calib {

std::vector<Eigen::Index> DensityOrder(const double* z, Eigen::Index n) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(),
                   [z](Eigen::Index a, Eigen::Index b) { return std::abs(z[a]) < std::abs(z[b]); });
  return order;
}

}  // namespace calib
