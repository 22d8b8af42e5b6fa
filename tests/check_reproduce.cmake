# calibrate --curves data/soils.csv, twice, into a scratch directory: both outputs must
# equal the committed generated/traction_params.hpp byte for byte.
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
foreach(run 1 2)
  execute_process(COMMAND "${EXE}" --curves "${SOURCE}/data/soils.csv" --out "${WORKDIR}/run${run}.hpp"
                          --report "${WORKDIR}/report${run}.json" -q
                  RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate failed (${rc}): ${err}")
  endif()
endforeach()
file(READ "${WORKDIR}/run1.hpp" a)
file(READ "${WORKDIR}/run2.hpp" b)
string(REPLACE "run2.hpp --report ${WORKDIR}/report2.json" "run1.hpp --report ${WORKDIR}/report1.json" b "${b}")
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
if(NOT a STREQUAL b)
  message(FATAL_ERROR "two runs on the same input gave different headers")
endif()
file(READ "${WORKDIR}/report1.json" ra)
file(READ "${WORKDIR}/report2.json" rb)
string(REPLACE "run2.hpp --report ${WORKDIR}/report2.json" "run1.hpp --report ${WORKDIR}/report1.json" rb "${rb}")
if(NOT ra STREQUAL rb)
  message(FATAL_ERROR "two runs on the same input gave different reports")
endif()
# The header records the command that made it; this run's differs from the README's
# main job (`calibrate --curves data/soils.csv`, the committed header's) in its paths.
string(REGEX MATCH "// regenerate with: [^\n]*" line "${a}")
set(expected "// regenerate with: calibrate --curves ${SOURCE}/data/soils.csv --out ${WORKDIR}/run1.hpp --report ${WORKDIR}/report1.json -q")
if(NOT line STREQUAL expected)
  message(FATAL_ERROR "the header records '${line}', not the command that made it:\n  ${expected}")
endif()
string(REPLACE "${line}" "// regenerate with: calibrate --curves data/soils.csv" a "${a}")
if(NOT a STREQUAL committed)
  message(FATAL_ERROR "generated/traction_params.hpp is out of date. Regenerate it from the "
                      "source tree with:\n  ./build/cli/calibrate --curves data/soils.csv")
endif()
