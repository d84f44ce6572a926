// Library arrays as numpy arrays without copies: views into memory another
// Python object owns (kept alive as the view's base), or arrays that take
// over a result's buffer.
#pragma once

#include <pybind11/numpy.h>

#include <memory>

#include "calib/detections.hpp"

namespace calib::python {

template <typename Scalar>
pybind11::array View(const Eigen::Array<Scalar, Eigen::Dynamic, 1>& a, pybind11::handle owner) {
  return pybind11::array(pybind11::dtype::of<Scalar>(), {a.size()},
                         {static_cast<pybind11::ssize_t>(sizeof(Scalar))}, a.data(), owner);
}

// [N, 7], column-major as the library stores it (numpy order 'F').
inline pybind11::array View(const BoxArray& a, pybind11::handle owner) {
  const auto s = static_cast<pybind11::ssize_t>(sizeof(double));
  return pybind11::array(pybind11::dtype::of<double>(),
                         {a.rows(), static_cast<Eigen::Index>(kBoxDims)}, {s, s * a.rows()},
                         a.data(), owner);
}

// A view that cannot be written: validated detections stay as validated.
template <typename EigenArray>
pybind11::array ReadOnlyView(const EigenArray& a, pybind11::handle owner) {
  pybind11::array out = View(a, owner);
  out.attr("flags").attr("writeable") = false;
  return out;
}

// Moves `a` to the heap and returns a writeable numpy array over it that
// frees it when the array goes.
template <typename EigenArray>
pybind11::array TakeOver(EigenArray&& a) {
  using Plain = std::decay_t<EigenArray>;
  auto heap = std::make_unique<Plain>(std::move(a));
  Plain* raw = heap.get();
  pybind11::capsule owner(heap.release(), [](void* p) { delete static_cast<Plain*>(p); });
  return View(*raw, owner);
}

}  // namespace calib::python
