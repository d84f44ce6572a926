# The Python package calib (DESIGN section 10): the extension calib._calib
# (pybind11) and the pure-Python modules, laid out in the build tree as
# <build>/python/calib/ so that PYTHONPATH=<build>/python makes `import calib`
# work, and installed by `cmake --install` into CALIB_PYTHON_INSTALL_DIR.
set(CALIB_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/calib)

# NO_EXTRAS: no link-time optimisation across calib's objects (the arithmetic stays as
# the command line compiles it), no stripping.
pybind11_add_module(calib_python MODULE NO_EXTRAS
  src/artefact_binding.cpp
  src/density_binding.cpp
  src/detections_binding.cpp
  src/errors.cpp
  src/estimator_binding.cpp
  src/evaluate_binding.cpp
  src/fit_binding.cpp
  src/json_convert.cpp
  src/match_binding.cpp
  src/module.cpp
  src/python_values.cpp
  src/settings_binding.cpp)
target_link_libraries(calib_python PRIVATE calib::density calib::cli_options calib::io calib::fitters TBB::tbb)
set_target_properties(calib_python PROPERTIES
  OUTPUT_NAME _calib
  LIBRARY_OUTPUT_DIRECTORY ${CALIB_PYTHON_PACKAGE_DIR})

# The pure-Python files, copied beside the extension (configure_file re-copies
# a file whenever it changes).
set(CALIB_PYTHON_SOURCES
  __init__.py
  _artefact.py
  _density.py
  _detections.py
  _estimators.py
  _evaluate.py
  _match.py)
foreach(file IN LISTS CALIB_PYTHON_SOURCES)
  configure_file(calib/${file} ${CALIB_PYTHON_PACKAGE_DIR}/${file} COPYONLY)
endforeach()

# The usual layout under a prefix: P/lib/python3.X/site-packages/calib.
set(CALIB_PYTHON_INSTALL_DIR
  "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
  CACHE STRING "Where cmake --install puts the calib Python package (relative to the prefix)")
install(TARGETS calib_python LIBRARY DESTINATION ${CALIB_PYTHON_INSTALL_DIR}/calib)
# The Ceres module beside the extension, where the extension looks first.
install(TARGETS calib_ceres_module LIBRARY DESTINATION ${CALIB_PYTHON_INSTALL_DIR}/calib)
list(TRANSFORM CALIB_PYTHON_SOURCES PREPEND ${CALIB_PYTHON_PACKAGE_DIR}/ OUTPUT_VARIABLE installed)
install(FILES ${installed} DESTINATION ${CALIB_PYTHON_INSTALL_DIR}/calib)

if(CALIB_BUILD_TESTS)
  # The pytest suite, run by ctest with the build tree's package and program.
  add_test(NAME python_tests
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;CALIB_BINARY=$<TARGET_FILE:calib>;CALIB_GOLDEN_DIR=${PROJECT_SOURCE_DIR}/tests/golden/data;CALIB_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp"
    TIMEOUT 1200 COST 33)
  # cmake --install puts an importable package under a prefix.
  set(prefix ${CMAKE_CURRENT_BINARY_DIR}/install-test)
  add_test(NAME python_install
    COMMAND sh -c "rm -rf '${prefix}' && '${CMAKE_COMMAND}' --install '${PROJECT_BINARY_DIR}' --prefix '${prefix}' >/dev/null && cd / && PYTHONPATH='${prefix}/${CALIB_PYTHON_INSTALL_DIR}' '${Python3_EXECUTABLE}' -c 'import calib, sys; assert calib.__file__.startswith(sys.argv[1]), calib.__file__; print(calib.read_detections(sys.argv[2]))' '${prefix}' '${PROJECT_SOURCE_DIR}/tests/golden/data/noreg.h5'")
endif()
