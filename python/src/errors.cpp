#include "errors.hpp"

#include "calib/error.hpp"

namespace py = pybind11;

namespace calib::python {

void RegisterErrors(py::module_& m) {
  static py::exception<Error> fit_error(m, "FitError", PyExc_ValueError);
  fit_error.doc() =
      "A fit could not produce a result (the command line's exit status 4), e.g. a threshold "
      "that leaves no calibration detection. A ValueError.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const MissingFile& e) {
      PyErr_SetString(PyExc_FileNotFoundError, e.what());
    } catch (const Error& e) {
      switch (e.code()) {
        case ErrorCode::kUsage:
        case ErrorCode::kInvalidData:
          PyErr_SetString(PyExc_ValueError, e.what());
          return;
        case ErrorCode::kFitFailed:
          PyErr_SetString(fit_error.ptr(), e.what());
          return;
        case ErrorCode::kOther:
          PyErr_SetString(PyExc_OSError, e.what());
          return;
      }
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
}

}  // namespace calib::python
