// The compiled part of the Python package: calib._calib. The public API is
// the pure-Python layer in python/calib/, which checks arguments and dtypes
// and calls these functions.
#include <pybind11/pybind11.h>

#include "artefact_handle.hpp"
#include "calib/version.hpp"
#include "density_binding.hpp"
#include "detections_handle.hpp"
#include "errors.hpp"
#include "settings_binding.hpp"

PYBIND11_MODULE(_calib, m) {
  m.doc() = "calib's compiled core (use the calib package, not this module)";
  m.attr("__version__") = std::string(calib::Version());
  calib::python::RegisterErrors(m);
  calib::python::RegisterDetections(m);
  calib::python::RegisterArtefact(m);
  calib::python::RegisterFit(m);
  calib::python::RegisterEvaluate(m);
  calib::python::RegisterEstimators(m);
  calib::python::RegisterSettings(m);
  calib::python::RegisterDensity(m);
  calib::python::RegisterMatch(m);
}
