# The tool never depends on the table it generates (issue 12, item 3). A build tree whose
# traction_params.hpp is of another schema version (a copy of the committed header with
# the version changed and a declaration this runtime does not know):
#   1. builds calibrate;
#   2. cannot build the firmware example (the runtime's static_assert): the header really
#      is unreadable to the code that embeds it;
#   3. calibrate refuses its built-in table (that header) for setpoint, naming the schema;
#   4. calibrate regenerates the header from data/soils.csv, byte for byte the committed one;
#   5. then the rest builds, the firmware example runs, setpoint answers.
#   cmake -DSOURCE=tree -DBINARY=dir -DGENERATOR=... [-DLAUNCHER=ccache] [-DBUILD_TYPE=Release]
#         -P check_schema_change.cmake
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${BINARY}")
set(params "${BINARY}/params")
set(build "${BINARY}/build")
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
string(REGEX REPLACE "kSchemaVersion = [0-9]+;" "kSchemaVersion = 99;" other "${committed}")
string(REPLACE "inline constexpr int kCurveCount" "inline constexpr int kFutureField = 1;\ninline constexpr int kCurveCount"
               other "${other}")
if(other STREQUAL committed OR NOT other MATCHES "kSchemaVersion = 99;")
  message(FATAL_ERROR "could not make a header of another schema from the committed one")
endif()
file(WRITE "${params}/traction_params.hpp" "${other}")

function(run expect)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  list(JOIN ARGN " " cmd)
  if(expect STREQUAL "ok" AND NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n${out}\n${err}")
  elseif(expect STREQUAL "fail" AND rc EQUAL 0)
    message(FATAL_ERROR "should have failed: ${cmd}\n${out}")
  endif()
  set(out "${out}${err}" PARENT_SCOPE)
endfunction()

set(options -DTRACTION_PARAMS_DIR=${params} -DTRACTION_BUILD_TESTS=OFF -DTRACTION_BUILD_BENCHMARKS=OFF
            -DTRACTION_INSTALL=OFF -DCMAKE_BUILD_TYPE=${BUILD_TYPE})
if(LAUNCHER)
  list(APPEND options -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
run(ok ${CMAKE_COMMAND} -S ${SOURCE} -B ${build} -G ${GENERATOR} ${options})
run(ok ${CMAKE_COMMAND} --build ${build} --parallel 2 --target calibrate)
message(STATUS "1. calibrate built against a header of schema 99")

run(fail ${CMAKE_COMMAND} --build ${build} --target traction_firmware_example)
if(NOT out MATCHES "another schema version")
  message(FATAL_ERROR "the firmware example failed, but not on the schema check:\n${out}")
endif()
message(STATUS "2. the firmware example does not build with it (static_assert on the schema)")

set(calibrate "${build}/cli/calibrate")
set(point --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
run(fail ${calibrate} setpoint ${point})
if(NOT out MATCHES "schema version 99")
  message(FATAL_ERROR "setpoint on a built-in table of schema 99 did not say so:\n${out}")
endif()
message(STATUS "3. calibrate setpoint refuses the built-in table: ${out}")

run(ok ${calibrate} --curves ${SOURCE}/data/soils.csv --out ${params}/traction_params.hpp -q)
file(READ "${params}/traction_params.hpp" regenerated)
if(NOT regenerated STREQUAL committed)
  message(FATAL_ERROR "the regenerated header differs from generated/traction_params.hpp")
endif()
message(STATUS "4. regenerated: the committed header, byte for byte")

run(ok ${CMAKE_COMMAND} --build ${build} --parallel 2)
run(ok ${build}/examples/firmware/traction_firmware_example)
run(ok ${calibrate} setpoint ${point})
message(STATUS "5. the rest built; the firmware example runs; setpoint answers")
