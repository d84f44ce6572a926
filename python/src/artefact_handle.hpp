// A fitted artefact as the extension holds it. Python code sees it only
// through its JSON document (io::ArtefactToJson), so that the fields of
// calib::Artefact can change without touching the package.
#pragma once

#include <pybind11/pybind11.h>

#include "calib/artefact.hpp"

namespace calib::python {

struct ArtefactHandle {
  Artefact a;
};

void RegisterArtefact(pybind11::module_& m);
void RegisterFit(pybind11::module_& m);
void RegisterEvaluate(pybind11::module_& m);
void RegisterEstimators(pybind11::module_& m);

}  // namespace calib::python
