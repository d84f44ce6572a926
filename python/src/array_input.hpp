// numpy arrays in: the forms the Python layer hands over (it has checked
// dtypes and shapes and made every array one of these), copied once into
// the library's own storage.
#pragma once

#include <pybind11/numpy.h>

#include <optional>
#include <string>

#include "calib/detections.hpp"
#include "calib/error.hpp"

namespace calib::python {

using Int64In = pybind11::array_t<std::int64_t, pybind11::array::forcecast>;
using Int32In = pybind11::array_t<std::int32_t, pybind11::array::forcecast>;
using ByteIn = pybind11::array_t<std::uint8_t, pybind11::array::forcecast>;
using DoubleIn = pybind11::array_t<double, pybind11::array::forcecast>;

template <typename EigenVector, typename NumpyIn>
EigenVector CopyVector(const NumpyIn& in) {
  const auto v = in.template unchecked<1>();
  EigenVector out(v.shape(0));
  for (pybind11::ssize_t i = 0; i < v.shape(0); ++i) out(i) = v(i);
  return out;
}

inline BoxArray CopyBoxes(const DoubleIn& in) {
  const auto v = in.unchecked<2>();
  BoxArray out(v.shape(0), kBoxDims);
  for (int k = 0; k < kBoxDims; ++k)
    for (pybind11::ssize_t i = 0; i < v.shape(0); ++i) out(i, k) = v(i, k);
  return out;
}

inline std::optional<Eigen::ArrayXd> OptionalVector(const std::optional<DoubleIn>& in) {
  if (!in) return std::nullopt;
  return CopyVector<Eigen::ArrayXd>(*in);
}
inline std::optional<BoxArray> OptionalBoxes(const std::optional<DoubleIn>& in) {
  if (!in) return std::nullopt;
  return CopyBoxes(*in);
}

// The reader's checks (DESIGN section 3) on rows built from arrays: shapes,
// then every row rule. A violation is invalid data (ValueError) naming
// `owner` ("Detections", "ConfidenceCalibrator.fit"), the argument and the row.
inline void CheckArrays(const Detections& d, const std::string& owner) {
  auto v = FindShapeViolation(d);
  if (!v) v = FindRowViolation(d, 0, d.size());
  if (!v) return;
  std::string msg = owner + ": argument '" + v->dataset + "'";
  if (v->row >= 0) msg += ", row " + std::to_string(v->row);
  ThrowInvalidData(msg + ": " + v->rule);
}

}  // namespace calib::python
