# The tool never depends on the table it generates. CALIBRATE is
# calibrate built (calib.tests.cmake) with a built-in table of another schema version:
# the committed header with kSchemaVersion 99 and a declaration this runtime does not
# know, in OTHER. Its objects and libraries are the ones `calibrate` links. Checked:
#   0. none of them has PARAMS_DIR (where traction_params.hpp is) on its include path
#      (INCLUDES: their include directories, usage requirements included, '|'-separated),
#      so none can compile the header, whatever its schema;
#   1. the firmware example does not compile with OTHER's header (the runtime's
#      static_assert): the header really is unreadable to code that embeds it;
#   2. CALIBRATE refuses its built-in table for setpoint, naming schema version 99;
#   3. CALIBRATE regenerates the header from data/soils.csv: the committed one, byte for byte;
#   4. the firmware example compiles with the regenerated header and runs.
#   cmake -DCALIBRATE=exe -DOTHER=dir -DCXX=c++ -DSOURCE=tree -DWORKDIR=dir -DPARAMS_DIR=dir
#         -DINCLUDES=a|b|... -P check_schema_change.cmake
cmake_minimum_required(VERSION 3.25)
include(${CMAKE_CURRENT_LIST_DIR}/run_step.cmake)
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
set(firmware ${SOURCE}/examples/firmware/host_main.cc)
set(strict -std=c++17 -O2 -fno-exceptions -fno-rtti -I${SOURCE}/runtime/include)

string(REPLACE "|" ";" includes "${INCLUDES}")
if(NOT "${SOURCE}/runtime/include" IN_LIST includes)
  message(FATAL_ERROR "INCLUDES does not list the runtime's include directory: ${INCLUDES}")
endif()
foreach(dir IN LISTS includes)
  if(dir STREQUAL PARAMS_DIR OR dir STREQUAL OTHER)
    message(FATAL_ERROR "calibrate's code has the generated header's directory ${dir} on its include path")
  endif()
endforeach()
message(STATUS "0. calibrate's code has no generated header on its include path")

run_step(fail ${CXX} ${strict} -I${OTHER} -fsyntax-only ${firmware})
if(NOT log MATCHES "another schema version")
  message(FATAL_ERROR "the firmware example failed, but not on the schema check:\n${log}")
endif()
message(STATUS "1. the firmware example does not compile with the header of schema 99")

run_step(fail ${CALIBRATE} setpoint --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
if(NOT log MATCHES "schema version 99")
  message(FATAL_ERROR "setpoint on a built-in table of schema 99 did not say so:\n${log}")
endif()
message(STATUS "2. calibrate (built with it) refuses it for setpoint: ${log}")

run_step(ok ${CALIBRATE} --curves ${SOURCE}/data/soils.csv --out ${WORKDIR}/traction_params.hpp -q)
file(READ "${WORKDIR}/traction_params.hpp" regenerated)
file(READ "${SOURCE}/generated/traction_params.hpp" committed)
if(NOT regenerated STREQUAL committed)
  message(FATAL_ERROR "the regenerated header differs from generated/traction_params.hpp")
endif()
message(STATUS "3. it regenerates the header: the committed one, byte for byte")

run_step(ok ${CXX} ${strict} -I${WORKDIR} ${firmware} -o ${WORKDIR}/firmware)
run_step(ok ${WORKDIR}/firmware)
message(STATUS "4. the firmware example compiles with it and runs")
