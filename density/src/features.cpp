#include "calib/density/features.hpp"

#include <cmath>
#include <sstream>

#include "calib/error.hpp"

namespace calib::density {

void FeatureView::CopyRows(Eigen::Index begin, Eigen::Index count, double* out) const {
  const Eigen::Index n = count * cols_, first = begin * cols_;
  if (f32_) {
    for (Eigen::Index k = 0; k < n; ++k) out[k] = static_cast<double>(f32_[first + k]);
  } else {
    for (Eigen::Index k = 0; k < n; ++k) out[k] = f64_[first + k];
  }
}

RowMatrixXd FeatureView::Gather(std::span<const Eigen::Index> rows) const {
  RowMatrixXd out(static_cast<Eigen::Index>(rows.size()), cols_);
  for (size_t i = 0; i < rows.size(); ++i) CopyRows(rows[i], 1, out.row(static_cast<Eigen::Index>(i)).data());
  return out;
}

void CheckFinite(const FeatureView& x, const FeatureSource& source) {
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) {
      const double v = x.at(i, j);
      if (std::isfinite(v)) continue;
      std::ostringstream msg;
      msg << source.name << ", row " << i << ", column " << j << ": the feature is " << v
          << "; every query feature must be finite (drop or repair the row)";
      ThrowInvalidData(msg.str());
    }
  }
}

void CheckLabels(std::span<const int> labels, int num_classes, const FeatureSource& source) {
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] >= 0 && labels[i] < num_classes) continue;
    ThrowInvalidData(source.label_name + ", row " + std::to_string(i) + ": label " +
                     std::to_string(labels[i]) + " is outside [0, " + std::to_string(num_classes) +
                     "), the range of the classes");
  }
}

}  // namespace calib::density
