// Helpers of the density tests: the fixtures of tests/golden/density/
// (written by make_density_golden.py with scikit-learn, numpy and PyTorch)
// as Eigen arrays, and a density model fitted with given settings.
#pragma once

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/density/model.hpp"
#include "support.hpp"

namespace calib::test {

inline nlohmann::json DensityFixture(const std::string& name) {
  return LoadJson(std::string(CALIB_GOLDEN_DIR) + "/../density/" + name);
}

// A JSON number, or -inf for null (the fixtures' -inf log-densities).
inline double NumberOrMinusInf(const nlohmann::json& v) {
  return v.is_null() ? -std::numeric_limits<double>::infinity() : v.get<double>();
}

inline density::RowMatrixXd Matrix(const nlohmann::json& rows) {
  density::RowMatrixXd m(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows[0].size()));
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) m(i, j) = rows[static_cast<size_t>(i)][static_cast<size_t>(j)].get<double>();
  return m;
}

inline density::RowMatrixXf MatrixF(const nlohmann::json& rows) { return Matrix(rows).cast<float>(); }

inline Eigen::VectorXd Vector(const nlohmann::json& values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = NumberOrMinusInf(values[static_cast<size_t>(i)]);
  return v;
}

inline std::vector<int> Labels(const nlohmann::json& values) { return values.get<std::vector<int>>(); }

// |a - b| <= rel * |b| (and equal infinities).
inline bool RelativelyClose(double a, double b, double rel) {
  if (std::isinf(b)) return a == b;
  return std::abs(a - b) <= rel * std::abs(b) || std::abs(a - b) <= rel * 1e-300;
}

// A fit request for `estimator` with settings changed from text.
inline density::DensityFitRequest Request(const std::string& estimator,
                                          const std::vector<std::pair<std::string, std::string>>& set = {},
                                          std::uint64_t seed = 0) {
  density::DensityFitRequest r;
  r.estimator = density::FindEstimator(estimator);
  r.settings = density::DefaultSettings(*r.estimator);
  for (const auto& [name, value] : set) r.settings.Set(name, value, "test");
  r.seed = seed;
  return r;
}

}  // namespace calib::test
