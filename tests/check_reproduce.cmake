# calibrate --curves data/soils.csv, twice, into a scratch directory (run from the source
# tree, as the README says, so that the report names the input data/soils.csv): both
# outputs must equal the committed generated/traction_params.hpp and its report
# generated/traction_params.report.json, but for what records the run itself: the
# header's "regenerate with" line names this run's --out, and the report's "provenance"
# (version, commit, command line) says which run made it.
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
foreach(run 1 2)
  execute_process(COMMAND "${EXE}" --curves data/soils.csv --out "${WORKDIR}/run${run}.hpp"
                          --report "${WORKDIR}/report${run}.json" -q
                  WORKING_DIRECTORY "${SOURCE}" RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate failed (${rc}): ${err}")
  endif()
  file(READ "${WORKDIR}/run${run}.hpp" header${run})
  set(line "// regenerate with: calibrate --curves data/soils.csv --out ${WORKDIR}/run${run}.hpp\n")
  string(FIND "${header${run}}" "${line}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "run ${run}'s header does not record the command that made it:\n  ${line}")
  endif()
  # The committed header is the README's main job's, without --out.
  string(REPLACE "${line}" "// regenerate with: calibrate --curves data/soils.csv\n" header${run} "${header${run}}")
  file(READ "${WORKDIR}/report${run}.json" report${run})
  string(JSON report${run} REMOVE "${report${run}}" provenance)
endforeach()
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
file(READ "${SOURCE}/generated/traction_params.report.json" committed_report)
string(JSON committed_report REMOVE "${committed_report}" provenance)
if(NOT header1 STREQUAL header2)
  message(FATAL_ERROR "two runs on the same input gave different headers")
endif()
if(NOT report1 STREQUAL report2)
  message(FATAL_ERROR "two runs on the same input gave different reports")
endif()
if(NOT header1 STREQUAL committed OR NOT report1 STREQUAL committed_report)
  message(FATAL_ERROR "generated/traction_params.hpp or its report is out of date. Regenerate "
                      "them from the source tree with:\n  ./build/cli/calibrate --curves data/soils.csv "
                      "--report generated/traction_params.report.json")
endif()
