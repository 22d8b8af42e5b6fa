# The header depends on the input's bytes and the options only.
#   1, 2: calibrate --curves data/soils.csv from the source tree (as the README says, so
#         that the report names the input data/soils.csv), twice: header and report
#         (but for the report's "provenance", which names this run) equal the committed
#         generated/traction_params.hpp and generated/traction_params.report.json;
#   3:    a copy of the file in another folder, calibrated from there with a relative
#         --out: the same header bytes;
#   4:    with fitting controls, then the header's own "regenerate with" line run from the
#         input's folder: the same bytes again (the line is a command that remakes it).
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}/elsewhere/deeper")
function(calibrate_in dir)
  execute_process(COMMAND "${EXE}" ${ARGN} -q WORKING_DIRECTORY "${dir}" RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate ${ARGN} in ${dir} failed (${rc}): ${err}")
  endif()
endfunction()
foreach(run 1 2)
  calibrate_in("${SOURCE}" --curves data/soils.csv --out "${WORKDIR}/run${run}.hpp" --report "${WORKDIR}/report${run}.json")
  file(READ "${WORKDIR}/run${run}.hpp" header${run})
  file(READ "${WORKDIR}/report${run}.json" report${run})
  string(JSON report${run} REMOVE "${report${run}}" provenance)
endforeach()
file(COPY_FILE "${SOURCE}/data/soils.csv" "${WORKDIR}/elsewhere/deeper/soils.csv")
calibrate_in("${WORKDIR}/elsewhere" --curves deeper/soils.csv --out b.hpp)
file(READ "${WORKDIR}/elsewhere/b.hpp" header3)
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
file(READ "${SOURCE}/generated/traction_params.report.json" committed_report)
string(JSON committed_report REMOVE "${committed_report}" provenance)
if(NOT header1 STREQUAL header2)
  message(FATAL_ERROR "two runs on the same input gave different headers")
endif()
if(NOT report1 STREQUAL report2)
  message(FATAL_ERROR "two runs on the same input gave different reports")
endif()
if(NOT header3 STREQUAL header1)
  message(FATAL_ERROR "the same input from another folder with another --out gave another header:\n"
                      "${WORKDIR}/run1.hpp and ${WORKDIR}/elsewhere/b.hpp differ")
endif()
foreach(path "${SOURCE}" "${WORKDIR}" "data/" "b.hpp")
  string(FIND "${header1}" "${path}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "the header names the path '${path}'")
  endif()
endforeach()
if(NOT header1 STREQUAL committed OR NOT report1 STREQUAL committed_report)
  message(FATAL_ERROR "generated/traction_params.hpp or its report is out of date. Regenerate "
                      "them from the source tree with:\n  ./build/cli/calibrate --curves data/soils.csv "
                      "--report generated/traction_params.report.json")
endif()

calibrate_in("${WORKDIR}" --curves "${WORKDIR}/elsewhere/deeper/soils.csv" --out controls.hpp
             --fix c1=0,b1=0 --bounds b0=0.5:60 --starts 2 --seed 7 --max-iterations 400)
file(READ "${WORKDIR}/controls.hpp" controls)
if(NOT controls MATCHES "// regenerate with: calibrate ([^\n]*)\n")
  message(FATAL_ERROR "no regenerate line in the header:\n${controls}")
endif()
set(line "${CMAKE_MATCH_1}")
set(expected "--curves soils.csv --method joint --model auto --fix c1=0,b1=0 --bounds b0=0.5:60 --max-iterations 400 --starts 2 --seed 7")
if(NOT line STREQUAL expected)
  message(FATAL_ERROR "the regenerate line is 'calibrate ${line}', not 'calibrate ${expected}'")
endif()
separate_arguments(line UNIX_COMMAND "${line}")
calibrate_in("${WORKDIR}/elsewhere/deeper" ${line} --out "${WORKDIR}/again.hpp")
file(READ "${WORKDIR}/again.hpp" again)
if(NOT again STREQUAL controls)
  message(FATAL_ERROR "the header's regenerate line made another header")
endif()
message(STATUS "the same header from two folders and two --out; its regenerate line remakes it")
