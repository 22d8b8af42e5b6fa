# calibrate --curves data/soils.csv, twice, into a scratch directory: both outputs must
# equal the committed generated/traction_params.hpp and its report
# generated/traction_params.report.json byte for byte (run from the source tree, as the
# README says, so that the report names the input data/soils.csv).
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
foreach(run 1 2)
  execute_process(COMMAND "${EXE}" --curves data/soils.csv --out "${WORKDIR}/run${run}.hpp"
                          --report "${WORKDIR}/report${run}.json" -q
                  WORKING_DIRECTORY "${SOURCE}" RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate failed (${rc}): ${err}")
  endif()
endforeach()
file(READ "${WORKDIR}/run1.hpp" a)
file(READ "${WORKDIR}/run2.hpp" b)
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
file(READ "${SOURCE}/generated/traction_params.report.json" committed_report)
if(NOT a STREQUAL b)
  message(FATAL_ERROR "two runs on the same input gave different headers")
endif()
file(READ "${WORKDIR}/report1.json" ra)
file(READ "${WORKDIR}/report2.json" rb)
if(NOT ra STREQUAL rb)
  message(FATAL_ERROR "two runs on the same input gave different reports")
endif()
if(NOT a STREQUAL committed OR NOT ra STREQUAL committed_report)
  message(FATAL_ERROR "generated/traction_params.hpp or its report is out of date. Regenerate "
                      "them from the source tree with:\n  ./build/cli/calibrate --curves data/soils.csv "
                      "--out generated/traction_params.hpp --report generated/traction_params.report.json")
endif()
