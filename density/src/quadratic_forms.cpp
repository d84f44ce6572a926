#include "quadratic_forms.hpp"

#include "calib/density/features.hpp"

namespace calib::density::detail {

void UpperQuadraticForms(const double* rows, Eigen::Index count, Eigen::Index d, const double* mu,
                         const Eigen::MatrixXd& upper, double* out) {
  const Eigen::Map<const RowMatrixXd> x(rows, count, d);
  const Eigen::Map<const Eigen::RowVectorXd> m(mu, d);
  const RowMatrixXd centred = x.rowwise() - m;
  const RowMatrixXd y = centred * upper.triangularView<Eigen::Upper>();
  Eigen::Map<Eigen::VectorXd>(out, count) = y.rowwise().squaredNorm();
}

}  // namespace calib::density::detail
