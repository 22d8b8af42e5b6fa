# Runs `calibrate` on a documented file and on the same data in another form, and checks
# that both succeed and print the same summary (stdout), but for the lines that name
# the file or the solver's path to the same result.
#   -DEXE=calibrate -DREFERENCE="args;..." -DDIALECT="args;..." -DWORKDIR=dir
#   -DDROP=regex of lines left out of the comparison
#   -DEXPECT_STDERR=regex the dialect run's stderr must match (optional)
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
foreach(run REFERENCE DIALECT)
  string(REPLACE "@WORK@" "${WORKDIR}" args "${${run}}")
  execute_process(COMMAND "${EXE}" ${args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  WORKING_DIRECTORY "${WORKDIR}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${run} run `calibrate ${args}` failed (${rc}):\n${out}\n${err}")
  endif()
  string(REPLACE "\n" ";" lines "${out}")
  set(kept "")
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "${DROP}")
      string(APPEND kept "${line}\n")
    endif()
  endforeach()
  set(summary_${run} "${kept}")
  set(stderr_${run} "${err}")
endforeach()
if(DEFINED EXPECT_STDERR AND NOT stderr_DIALECT MATCHES "${EXPECT_STDERR}")
  message(FATAL_ERROR "the dialect run's stderr does not match '${EXPECT_STDERR}':\n${stderr_DIALECT}")
endif()
if(NOT summary_REFERENCE STREQUAL summary_DIALECT)
  file(WRITE "${WORKDIR}/reference.txt" "${summary_REFERENCE}")
  file(WRITE "${WORKDIR}/dialect.txt" "${summary_DIALECT}")
  message(FATAL_ERROR "the summaries differ (diff ${WORKDIR}/reference.txt ${WORKDIR}/dialect.txt):\n"
                      "--- reference\n${summary_REFERENCE}\n--- dialect\n${summary_DIALECT}")
endif()
