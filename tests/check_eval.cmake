# `calibrate eval` against the figures a report stores: the family's kappa'(s1) at k = 1
# and k = n (kappa_at_s1_range) and each stored curve's kappa'(s1) (curves[].kappa_at_s1), which
# the calibration computed with the same model function, so the printed numbers must be
# the same shortest round-trip texts. -DEXE=calibrate -DREPORT=report.json
cmake_minimum_required(VERSION 3.25)
file(READ "${REPORT}" report)
string(JSON s1 GET "${report}" s1)
string(JSON n GET "${report}" n_curves)
# eval ARGS at the slips 0;SLIPS (one process); `rows` the data rows, row i at SLIPS' i-th.
function(eval_rows slips)
  list(JOIN slips "," list)
  execute_process(COMMAND "${EXE}" eval --calibration "${REPORT}" ${ARGN} --slip "0,${list}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate eval ${ARGN} failed (${rc}): ${err}")
  endif()
  string(REPLACE "\n" ";" lines "${out}")
  list(REMOVE_AT lines 0 1)  # the header and the row at s = 0
  set(rows "${lines}" PARENT_SCOPE)
  set(printed "${out}" PARENT_SCOPE)
endfunction()
# Column COLUMN of data row ROW (of eval_rows) must be `expected`.
function(expect_cell row column expected what)
  list(GET rows ${row} line)
  string(REPLACE "," ";" cells "${line}")
  list(GET cells ${column} value)
  if(NOT value EQUAL expected)  # as doubles: the JSON reader prints 17 digits
    message(FATAL_ERROR "calibrate eval ${what}, column ${column}: ${value}, the report says ${expected}\n${printed}")
  endif()
endfunction()
string(JSON first GET "${report}" kappa_at_s1_range 0)
string(JSON last GET "${report}" kappa_at_s1_range 1)
eval_rows("${s1}" --k 1)
expect_cell(0 1 "${first}" "--k 1 at s = ${s1}")
eval_rows("${s1}" --k ${n})
expect_cell(0 1 "${last}" "--k ${n} at s = ${s1}")
string(JSON curves LENGTH "${report}" curves)
math(EXPR last_curve "${curves} - 1")
foreach(c RANGE ${last_curve})
  string(JSON label GET "${report}" curves ${c} label)
  string(JSON kappa_at_s1 GET "${report}" curves ${c} kappa_at_s1)
  # Bands: std_error, ci95_lo, ci95_hi, pi95_lo, pi95_hi at the band's 11th slip; one
  # process for the curve's figures at s1 and there.
  string(JSON slip GET "${report}" curves ${c} band95 slip 10)
  string(JSON se GET "${report}" curves ${c} band95 std_error 10)
  string(JSON ci_lo GET "${report}" curves ${c} band95 confidence 10 0)
  string(JSON ci_hi GET "${report}" curves ${c} band95 confidence 10 1)
  string(JSON pi_lo GET "${report}" curves ${c} band95 prediction 10 0)
  string(JSON pi_hi GET "${report}" curves ${c} band95 prediction 10 1)
  eval_rows("${s1};${slip}" --curve "${label}")
  set(at "--curve ${label} at s =")
  expect_cell(0 1 "${kappa_at_s1}" "${at} ${s1}")
  expect_cell(1 2 "${se}" "${at} ${slip}")
  expect_cell(1 3 "${ci_lo}" "${at} ${slip}")
  expect_cell(1 4 "${ci_hi}" "${at} ${slip}")
  expect_cell(1 5 "${pi_lo}" "${at} ${slip}")
  expect_cell(1 6 "${pi_hi}" "${at} ${slip}")
endforeach()
