# `calibrate eval` against the figures a report stores: the family's kappa'(s1) at k = 1
# and k = n (kappa50_range) and each stored curve's kappa'(s1) (curves[].kappa50), which
# the calibration computed with the same model function, so the printed numbers must be
# the same shortest round-trip texts. -DEXE=calibrate -DREPORT=report.json
cmake_minimum_required(VERSION 3.25)
file(READ "${REPORT}" report)
string(JSON s1 GET "${report}" s1)
string(JSON n GET "${report}" n_curves)
function(eval_at expected)
  execute_process(COMMAND "${EXE}" eval --calibration "${REPORT}" ${ARGN} --slip "0,${s1}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate eval ${ARGN} failed (${rc}): ${err}")
  endif()
  string(REPLACE "\n" ";" rows "${out}")
  list(GET rows 2 row)
  string(REPLACE "," ";" cells "${row}")
  list(GET cells 1 value)
  if(NOT value EQUAL expected)  # as doubles: the JSON reader prints 17 digits
    message(FATAL_ERROR "calibrate eval ${ARGN} at s1 = ${s1}: ${value}, the report says ${expected}\n${out}")
  endif()
endfunction()
string(JSON first GET "${report}" kappa50_range 0)
string(JSON last GET "${report}" kappa50_range 1)
eval_at("${first}" --k 1)
eval_at("${last}" --k ${n})
string(JSON curves LENGTH "${report}" curves)
math(EXPR last_curve "${curves} - 1")
foreach(c RANGE ${last_curve})
  string(JSON label GET "${report}" curves ${c} label)
  string(JSON kappa50 GET "${report}" curves ${c} kappa50)
  eval_at("${kappa50}" --curve "${label}")
endforeach()
