#include "calib/objectives/objective.hpp"

#include <cassert>

namespace calib {

double Objective::ValueAndGradient(const double*, double*) const {
  assert(false && "ValueAndGradient called on an objective without gradient");
  return 0.0;
}

}  // namespace calib
