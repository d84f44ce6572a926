#include "calib/grid.hpp"

#include <cmath>

namespace calib {

std::vector<double> DefaultThresholds() {
  std::vector<double> grid;
  for (int k = 1; k <= 12; ++k) grid.push_back(std::round(0.05 * k * 1e12) / 1e12);
  return grid;
}

}  // namespace calib
