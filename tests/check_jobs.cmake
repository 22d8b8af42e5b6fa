# `calibrate` on one thread and on three: the header, the report (but for its
# "provenance", which names the run's command line) and the summary on stdout are the
# same bytes.
#   -DEXE=calibrate -DCURVES=file.csv -DWORKDIR=dir -DARGS=extra,options
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${WORKDIR}")
string(REPLACE "," ";" args "${ARGS}")
foreach(jobs 1 3)
  set(dir "${WORKDIR}/jobs${jobs}")  # the same output names in each, as stdout names them
  file(MAKE_DIRECTORY "${dir}")
  execute_process(COMMAND "${EXE}" --curves "${CURVES}" --out table.hpp --report report.json --jobs ${jobs} ${args}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE summary${jobs} ERROR_VARIABLE err WORKING_DIRECTORY "${dir}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "calibrate --jobs ${jobs} failed (${rc}): ${err}")
  endif()
  file(READ "${dir}/table.hpp" header${jobs})
  file(READ "${dir}/report.json" report${jobs})
  string(JSON report${jobs} REMOVE "${report${jobs}}" provenance)
endforeach()
if(NOT header1 STREQUAL header3)
  message(FATAL_ERROR "the headers of --jobs 1 and --jobs 3 differ: diff ${WORKDIR}/jobs1/table.hpp ${WORKDIR}/jobs3/table.hpp")
endif()
if(NOT report1 STREQUAL report3)
  message(FATAL_ERROR "the reports of --jobs 1 and --jobs 3 differ: diff ${WORKDIR}/jobs1/report.json ${WORKDIR}/jobs3/report.json")
endif()
if(NOT summary1 STREQUAL summary3)
  message(FATAL_ERROR "the summaries of --jobs 1 and --jobs 3 differ:\n${summary1}\n---\n${summary3}")
endif()
