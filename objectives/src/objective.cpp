#include "calib/objectives/objective.hpp"

#include "calib/error.hpp"

namespace calib {

double Objective::ValueAndGradient(const double*, double*) const {
  // A fitter asks for a gradient only where HasGradient() says there is one.
  throw Error(ErrorCode::kOther, "internal error: the " + name() +
                                     " objective has no gradient, yet a fitter asked for one");
}

double Objective::ValueGradientHessian(const double*, double*, double*) const {
  throw Error(ErrorCode::kOther, "internal error: the " + name() +
                                     " objective has no Hessian, yet a fitter asked for one");
}

void UnpackMeanHessian(int k, const double* packed, double n, double* gradient, double* hessian) {
  int at = 0;
  for (int i = 0; i < k; ++i) {
    gradient[i] /= n;
    for (int j = i; j < k; ++j, ++at) hessian[i * k + j] = hessian[j * k + i] = packed[at] / n;
  }
}

}  // namespace calib
