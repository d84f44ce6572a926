# The example consumer (examples/consumer) against an installed calib, as a
# user would build it (cmake -P):
#   -DBUILD_DIR=<calib build tree> -DSOURCE_DIR=<calib sources> -DWORK=<scratch>
#   -DARTEFACT=<classification artefact> -DCXX=<compiler>
# Installs the build tree into WORK/prefix, configures and builds the consumer
# with find_package(calib) from that prefix only (its header comes from the
# installed calib export), and runs it.
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}${err}")
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " line "${ARGN}")
    message(FATAL_ERROR "consumer test: '${line}' failed (${rc})")
  endif()
endfunction()

file(REMOVE_RECURSE ${WORK})
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK}/build
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX}
    "-DCMAKE_CXX_FLAGS=-Wall -Wextra -Wpedantic -Werror"
    -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
    -DCALIB_ARTEFACT=${ARTEFACT} -DCALIB_THRESHOLD=0.3)
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/consumer)
