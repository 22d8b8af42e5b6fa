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
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
if(NOT a STREQUAL b)
  message(FATAL_ERROR "two runs on the same input gave different headers")
endif()
file(READ "${WORKDIR}/report1.json" ra)
file(READ "${WORKDIR}/report2.json" rb)
if(NOT ra STREQUAL rb)
  message(FATAL_ERROR "two runs on the same input gave different reports")
endif()
if(NOT a STREQUAL committed)
  message(FATAL_ERROR "generated/traction_params.hpp is out of date. Regenerate it from the "
                      "source tree with:\n  ./build/cli/calibrate --curves data/soils.csv "
                      "--out generated/traction_params.hpp")
endif()
