#include "calib/objectives/objective.hpp"

#include "calib/error.hpp"

namespace calib {

double Objective::ValueAndGradient(const double*, double*) const {
  // A fitter asks for a gradient only where HasGradient() says there is one.
  throw Error(ErrorCode::kOther, "internal error: the " + name() +
                                     " objective has no gradient, yet a fitter asked for one");
}

}  // namespace calib
