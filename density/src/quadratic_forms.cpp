#include "quadratic_forms.hpp"

#include <cstdlib>
#include <new>

#include "calib/kernels/density_kernels.hpp"

namespace calib::density::detail {

void UpperTriangle::Free::operator()(double* p) const { std::free(p); }

UpperTriangle::UpperTriangle(const Eigen::MatrixXd& upper)
    : d_(static_cast<std::size_t>(upper.rows())), stride_(kernels::QuadraticFormStride(d_)) {
  const std::size_t bytes = (d_ * stride_ * sizeof(double) + 63) / 64 * 64;
  values_.reset(static_cast<double*>(std::aligned_alloc(64, std::max<std::size_t>(bytes, 64))));
  if (!values_) throw std::bad_alloc();
  for (std::size_t k = 0; k < d_; ++k)
    for (std::size_t j = 0; j < stride_; ++j)
      values_[k * stride_ + j] = j >= k && j < d_ ? upper(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(j)) : 0.0;
}

void UpperTriangle::QuadraticForms(const double* rows, Eigen::Index count, const double* mu, double* out) const {
  kernels::ActiveDensityKernels().upper_quadratic_forms(rows, static_cast<std::size_t>(count), d_, mu,
                                                        values_.get(), stride_, out);
}

}  // namespace calib::density::detail
