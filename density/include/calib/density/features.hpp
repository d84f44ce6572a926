// Query features as the density estimators read them: a row-major [rows,
// cols] matrix of float32 (as detector caches store them) or float64 (as
// Python may pass them), not owned. Estimators compute in double; they widen
// a block of rows at a time, so a million float32 queries are never held
// twice.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>

namespace calib::density {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class FeatureView {
 public:
  FeatureView() = default;
  FeatureView(const float* data, Eigen::Index rows, Eigen::Index cols)
      : f32_(data), rows_(rows), cols_(cols) {}
  FeatureView(const double* data, Eigen::Index rows, Eigen::Index cols)
      : f64_(data), rows_(rows), cols_(cols) {}
  explicit FeatureView(const RowMatrixXf& m) : FeatureView(m.data(), m.rows(), m.cols()) {}
  explicit FeatureView(const RowMatrixXd& m) : FeatureView(m.data(), m.rows(), m.cols()) {}

  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }
  double at(Eigen::Index row, Eigen::Index col) const {
    const auto k = row * cols_ + col;
    return f32_ ? static_cast<double>(f32_[k]) : f64_[k];
  }
  // Rows [begin, begin + count) widened to double, row-major, into `out`
  // (count x cols values).
  void CopyRows(Eigen::Index begin, Eigen::Index count, double* out) const;
  // The rows listed in `rows`, in that order, as a double matrix.
  RowMatrixXd Gather(std::span<const Eigen::Index> rows) const;

 private:
  const float* f32_ = nullptr;
  const double* f64_ = nullptr;
  Eigen::Index rows_ = 0, cols_ = 0;
};

// Where features come from, for messages: "TRAIN.h5: dataset '/features/query'"
// or "features" (Python). Rows are reported as `row_offset + row`.
struct FeatureSource {
  std::string name = "features";
  std::string label_name = "label";
};

// Throws Error(kInvalidData) naming the first row and column (in row order)
// that is not finite: "<name>, row i, column j: value nan; ...".
void CheckFinite(const FeatureView& x, const FeatureSource& source);

// Throws Error(kInvalidData) naming the first row whose label is outside
// [0, num_classes).
void CheckLabels(std::span<const int> labels, int num_classes, const FeatureSource& source);

}  // namespace calib::density
