# Build-time fixtures of the deployment tests (cmake -P): a small simulated
# validation file, one artefact per method x scope of both tasks fitted on it
# with the calib program, and each artefact's exports at threshold 0.3.
#   -DCALIB=<calib program> -DOUT=<folder>
# Writes OUT/<id>.json (the full artefact), OUT/<id>.min.json (minimal JSON
# export), OUT/include/<id>.hpp (c-header export, namespace <id>) and
# OUT/include/all_exports.hpp (includes them all) and OUT/cases.inc (one
# CALIB_DEPLOY_CASE(id, task) line per artefact).
# Two extra ids end in _zdens: copies of a density-aware artefact whose
# fits say density_source "z_dens", so the z_dens path is exported too.
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " line "${ARGN}")
    message(FATAL_ERROR "deploy fixtures: '${line}' failed (${rc}):\n${out}${err}")
  endif()
endfunction()

file(REMOVE_RECURSE ${OUT})
file(MAKE_DIRECTORY ${OUT}/include)
run(${CALIB} synth --out ${OUT}/data --samples 200 --seed 3)
set(data ${OUT}/data/val.h5)

# task method scope fitter: every method of the method table (`calib methods
# --tsv`) in both scopes; smooth classification maps by ceres, the rest by de.
execute_process(COMMAND ${CALIB} methods --tsv OUTPUT_VARIABLE table RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "deploy fixtures: 'calib methods --tsv' failed (${rc})")
endif()
string(REPLACE "\n" ";" rows "${table}")
set(cases "")
foreach(row IN LISTS rows)
  if(row STREQUAL "")
    continue()
  endif()
  string(REPLACE "\t" ";" fields "${row}")
  list(GET fields 0 task)
  list(GET fields 1 method)
  list(GET fields 2 kind)
  set(fitter de)
  if(task STREQUAL "cls" AND kind STREQUAL "smooth")
    set(fitter ceres)
  endif()
  list(APPEND cases "${task} ${method} global ${fitter}" "${task} ${method} classwise ${fitter}")
endforeach()

set(ids "")
foreach(case IN LISTS cases)
  string(REPLACE " " ";" parts "${case}")
  list(GET parts 0 task)
  list(GET parts 1 method)
  list(GET parts 2 scope)
  list(GET parts 3 fitter)
  string(TOLOWER "${task}_${method}_${scope}" id)
  string(REPLACE "-" "_" id "${id}")
  # IR and HB are fitted in closed form: --fitter does not apply to them.
  set(route --fitter ${fitter})
  if(method STREQUAL "IR" OR method STREQUAL "HB")
    set(route "")
  endif()
  run(${CALIB} fit --data ${data} --task ${task} --method ${method} --scope ${scope}
      --thresholds 0.1,0.3 ${route} --seed 7 --quiet --out ${OUT}/${id}.json)
  list(APPEND ids "${id}")
endforeach()

# z_dens copies: the same parameters, density read as z_dens.
foreach(id cls_da_ps_classwise reg_da_ts_global)
  file(READ ${OUT}/${id}.json doc)
  string(JSON count LENGTH "${doc}" fits)
  math(EXPR last "${count} - 1")
  foreach(k RANGE ${last})
    string(JSON doc SET "${doc}" fits ${k} density_source "\"z_dens\"")
  endforeach()
  file(WRITE ${OUT}/${id}_zdens.json "${doc}")
  list(APPEND ids "${id}_zdens")
endforeach()

set(lines "")
set(includes "")
foreach(id IN LISTS ids)
  run(${CALIB} export --artefact ${OUT}/${id}.json --format json --threshold 0.3
      --out ${OUT}/${id}.min.json)
  run(${CALIB} export --artefact ${OUT}/${id}.json --format c-header --threshold 0.3
      --namespace ${id} --out ${OUT}/include/${id}.hpp)
  string(SUBSTRING "${id}" 0 3 task)
  string(APPEND lines "CALIB_DEPLOY_CASE(${id}, ${task})\n")
  string(APPEND includes "#include \"${id}.hpp\"\n")
endforeach()
file(WRITE ${OUT}/include/all_exports.hpp "#pragma once\n${includes}")
# Last, so that its time stamp tells the build that everything is there.
file(WRITE ${OUT}/cases.inc "${lines}")
