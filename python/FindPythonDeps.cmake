# Looks for what the Python package needs, quietly, and sets
#   CALIB_PYTHON_DEPS_FOUND    TRUE when all of it is there
#   CALIB_PYTHON_DEPS_MISSING  what is not, for the error message
# Python3_EXECUTABLE defaults to Debian's /usr/bin/python3: the python3 first
# on PATH may be another interpreter (pyenv) without numpy. Name your own with
# -DPython3_EXECUTABLE=/path/to/python3.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the calib package")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
set(CALIB_PYTHON_DEPS_MISSING "")
if(NOT Python3_Interpreter_FOUND OR NOT Python3_Development.Module_FOUND)
  list(APPEND CALIB_PYTHON_DEPS_MISSING "Python 3 with its headers (python3-dev)")
elseif(NOT Python3_NumPy_FOUND)
  list(APPEND CALIB_PYTHON_DEPS_MISSING "numpy for ${Python3_EXECUTABLE} (python3-numpy)")
endif()
if(Python3_Interpreter_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
  if(NOT pybind11_FOUND)
    list(APPEND CALIB_PYTHON_DEPS_MISSING "pybind11 (pybind11-dev)")
  endif()
endif()
if(CALIB_PYTHON_DEPS_MISSING STREQUAL "")
  set(CALIB_PYTHON_DEPS_FOUND ON)
else()
  set(CALIB_PYTHON_DEPS_FOUND OFF)
  string(REPLACE ";" " and " CALIB_PYTHON_DEPS_MISSING "${CALIB_PYTHON_DEPS_MISSING}")
  string(PREPEND CALIB_PYTHON_DEPS_MISSING "missing: ")
  message(STATUS "calib Python package not built: ${CALIB_PYTHON_DEPS_MISSING}")
endif()
