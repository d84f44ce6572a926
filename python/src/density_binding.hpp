// calib._calib's density functions (density_binding.cpp).
#pragma once

#include <pybind11/pybind11.h>

namespace calib::python {

void RegisterDensity(pybind11::module_& m);

}  // namespace calib::python
