# An example perception-stack component that uses an installed calib:
#   cmake -S examples/consumer -B build-consumer \
#         -DCMAKE_PREFIX_PATH=/opt/calib -DCALIB_ARTEFACT=$PWD/results/artefacts/cls-DA-IR-classwise-g0.2.json
#   cmake --build build-consumer && build-consumer/consumer
# It calibrates detections twice: with calib::runtime loading the artefact at
# run time, and with a header that `calib export` (the installed program,
# calib::calib) writes from the same artefact at build time.
cmake_minimum_required(VERSION 3.16)
project(calib_consumer LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(calib 0.1 REQUIRED)

set(CALIB_ARTEFACT "" CACHE FILEPATH "classification artefact (calib fit or calib sweep) to deploy")
set(CALIB_THRESHOLD "0.3" CACHE STRING "the threshold of the artefact's grid to deploy")
if(NOT CALIB_ARTEFACT)
  message(FATAL_ERROR "Set -DCALIB_ARTEFACT=<classification artefact JSON>, for example one of "
                      "results/artefacts/ written by calib sweep")
endif()

# The fit compiled in: regenerated whenever the artefact changes.
set(header_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${header_dir}/fitted_confidence.hpp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${header_dir}
  COMMAND calib::calib export --artefact ${CALIB_ARTEFACT} --format c-header
          --threshold ${CALIB_THRESHOLD} --namespace fitted --out ${header_dir}/fitted_confidence.hpp
  DEPENDS ${CALIB_ARTEFACT}
  COMMENT "calib export: ${CALIB_ARTEFACT} at threshold ${CALIB_THRESHOLD}"
  VERBATIM)

add_executable(consumer main.cpp ${header_dir}/fitted_confidence.hpp)
target_include_directories(consumer PRIVATE ${header_dir})
# calib::runtime is all the per-detection path needs; calib::core (libcalib)
# is here for the offline check: simulated detections and D-ECE.
target_link_libraries(consumer PRIVATE calib::runtime calib::core)
target_compile_definitions(consumer PRIVATE
  CALIB_ARTEFACT="${CALIB_ARTEFACT}" CALIB_THRESHOLD=${CALIB_THRESHOLD})
