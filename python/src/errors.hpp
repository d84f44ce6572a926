// How calib's errors reach Python: usage and invalid-data errors as
// ValueError, a failed fit as calib.FitError (a ValueError), a missing file
// as FileNotFoundError and other failures (I/O) as OSError, each with the
// command line's message.
#pragma once

#include <pybind11/pybind11.h>

#include <stdexcept>

namespace calib::python {

// A file that is not there: FileNotFoundError in Python.
class MissingFile : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void RegisterErrors(pybind11::module_& m);

}  // namespace calib::python
