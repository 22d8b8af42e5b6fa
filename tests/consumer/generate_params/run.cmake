# traction_generate_params through real configures and builds:
#   1. every bad argument fails at configure time, with its message;
#   2. fitting controls, REPORT and PLOTS reach calibrate: the table is made in two build
#      trees at other paths from copies of the curves in two folders, and both headers
#      are byte for byte what `calibrate` writes when run by hand from a third folder.
#   cmake -DCALIBRATE=exe -DCMAKE_DIR=cmake/ -DSOURCE=this dir -DBINARY=dir -DCURVES=file
#         -DGENERATOR=... -P run.cmake
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${BINARY}")
file(MAKE_DIRECTORY "${BINARY}/one" "${BINARY}/two/deeper" "${BINARY}/by_hand")
file(COPY_FILE "${CURVES}" "${BINARY}/one/soils.csv")
file(COPY_FILE "${CURVES}" "${BINARY}/two/deeper/soils.csv")

set(base -DTRACTION_CMAKE_DIR=${CMAKE_DIR} -DTRACTION_CALIBRATE_EXECUTABLE=${CALIBRATE} -G ${GENERATOR})
set(n 0)
function(expect_refused message)
  math(EXPR i "${n} + 1")
  set(n ${i} PARENT_SCOPE)
  list(JOIN ARGN ";" args)
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${BINARY}/bad${i} ${base} "-DTRACTION_ARGS=${args}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REPLACE "\n" " " err "${err}")
  string(REGEX REPLACE " +" " " err "${err}")
  if(rc EQUAL 0 OR NOT err MATCHES "${message}")
    message(FATAL_ERROR "traction_generate_params(${ARGN}) configured (${rc}) without '${message}':\n${err}")
  endif()
  message(STATUS "refused at configure time: ${ARGN}")
endfunction()
set(curves "${BINARY}/one/soils.csv")
expect_refused("METHOD 'Joint' is not paper or joint" CURVES ${curves} METHOD Joint)
expect_refused("MODEL 'linear' is not two_exponential, two_exponential_linear or auto" CURVES ${curves} MODEL linear)
expect_refused("FIX 'e1=0': expected NAME=... with NAME one of" CURVES ${curves} FIX e1=0)
expect_refused("FIX 'c1=zero': 'zero' is not a number" CURVES ${curves} FIX c1=zero)
expect_refused("FIX 'd=0': d is not a parameter of the model two_exponential" CURVES ${curves} MODEL two_exponential
               FIX c1=0 d=0)
expect_refused("BOUNDS 'b0=100': expected NAME=LOWER:UPPER" CURVES ${curves} BOUNDS b0=100)
expect_refused("BOUNDS 'b0=-1:5': expected NAME=LOWER:UPPER, numbers >= 0" CURVES ${curves} BOUNDS b0=-1:5)
expect_refused("BOUNDS 'b0=9:5': LOWER is above UPPER" CURVES ${curves} BOUNDS c0=0:3,b0=9:5)
expect_refused("MAX_ITERATIONS '0' is not an integer" CURVES ${curves} MAX_ITERATIONS 0)
expect_refused("STARTS '-1' is not an integer in \\[0, 10000\\]" CURVES ${curves} STARTS -1)
expect_refused("STARTS '10001' is not an integer in \\[0, 10000\\]" CURVES ${curves} STARTS 10001)
expect_refused("SEED '7x' is not an integer" CURVES ${curves} STARTS 2 SEED 7x)
expect_refused("SEED without STARTS > 0 has no effect" CURVES ${curves} SEED 7)
expect_refused("LANGUAGE 'Fortran' is not CXX or C" CURVES ${curves} LANGUAGE Fortran)
expect_refused("REPORT .* is the curves file or the table" CURVES ${curves} REPORT ${curves})
expect_refused("unknown arguments NOPE" CURVES ${curves} NOPE)
expect_refused("FIX given without a value" CURVES ${curves} FIX)
expect_refused("the curves file .*missing.csv does not exist" CURVES ${BINARY}/missing.csv)
expect_refused("the calibrate executable .*no_such_calibrate does not exist" CURVES ${curves}
               CALIBRATE ${BINARY}/no_such_calibrate)

set(controls FIX c1=0 b1=0 BOUNDS b0=0.5:60 STARTS 2 SEED 7 MAX_ITERATIONS 400)
set(tree_one "${BINARY}/one/build")
set(tree_two "${BINARY}/two/a/much/longer/build/path")
foreach(tree IN ITEMS "${tree_one}" "${tree_two}")
  if(tree STREQUAL tree_one)
    set(csv "${BINARY}/one/soils.csv")
  else()
    set(csv "${BINARY}/two/deeper/soils.csv")
  endif()
  set(args CURVES ${csv} ${controls} REPORT report.json PLOTS plots)
  list(JOIN args ";" args)
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${tree} ${base} "-DTRACTION_ARGS=${args}"
                  RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "configure in ${tree} failed: ${err}")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${tree} --target fw_traction_params
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "build in ${tree} failed: ${out}${err}")
  endif()
  if(NOT EXISTS "${tree}/report.json" OR NOT IS_DIRECTORY "${tree}/plots")
    message(FATAL_ERROR "REPORT and PLOTS were not written in ${tree}")
  endif()
endforeach()
file(READ "${tree_one}/traction_params/fw/traction_params.hpp" one)
file(READ "${tree_two}/traction_params/fw/traction_params.hpp" two)
if(NOT one STREQUAL two)
  message(FATAL_ERROR "two build trees made different headers:\n  ${tree_one}/traction_params/fw/traction_params.hpp\n"
                      "  ${tree_two}/traction_params/fw/traction_params.hpp")
endif()
execute_process(COMMAND ${CALIBRATE} --curves ../one/soils.csv --fix c1=0,b1=0 --bounds b0=0.5:60 --starts 2 --seed 7
                        --max-iterations 400 --out by_hand.hpp -q
                WORKING_DIRECTORY "${BINARY}/by_hand" RESULT_VARIABLE rc ERROR_VARIABLE err)
file(READ "${BINARY}/by_hand/by_hand.hpp" by_hand)
if(NOT rc EQUAL 0 OR NOT by_hand STREQUAL one)
  message(FATAL_ERROR "calibrate by hand (${rc}: ${err}) made another header than the build trees")
endif()
# MODEL's default is calibrate's, --model auto, which says what it chose.
if(NOT one MATCHES "regenerate with: calibrate --curves soils.csv --method joint --model auto --fix c1=0,b1=0 --bounds b0=0.5:60 --max-iterations 400 --starts 2 --seed 7\n// model: [a-z_]+, chosen by --model auto: AICc ")
  message(FATAL_ERROR "the header does not record the controls:\n${one}")
endif()
message(STATUS "two build trees and a run by hand: the same header, with the controls")
