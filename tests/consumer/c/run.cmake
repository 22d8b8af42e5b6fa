# Configures, builds and runs the C-only firmware project (tests/consumer/c) and checks
# that its table is the one made from CURVES; in add_subdirectory mode without a build
# type, which must stay empty.
#   cmake -DMODE=add_subdirectory|find_package -DSOURCE=tests/consumer/c -DBINARY=dir
#         -DCURVES=file.csv -DCALIBRATE=exe -DGENERATOR=... [-DPREFIX=install]
#         [-DTRACTION_SOURCE_DIR=tree] [-DDISABLE=Ceres,NLopt,...] -P run.cmake
cmake_minimum_required(VERSION 3.25)
include(${CMAKE_CURRENT_LIST_DIR}/../../run_step.cmake)
file(REMOVE_RECURSE "${BINARY}")
set(options -G ${GENERATOR} -DTRACTION_CONSUMER_MODE=${MODE} -DTRACTION_CONSUMER_CURVES=${CURVES})
if(MODE STREQUAL "find_package")
  list(APPEND options -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_BUILD_TYPE=Release)
else()
  list(APPEND options -DTRACTION_SOURCE_DIR=${TRACTION_SOURCE_DIR} -DTRACTION_CALIBRATE_EXECUTABLE=${CALIBRATE})
endif()
string(REPLACE "," ";" DISABLE "${DISABLE}")
foreach(p IN LISTS DISABLE)
  list(APPEND options -DCMAKE_DISABLE_FIND_PACKAGE_${p}=ON)
endforeach()
run_step(ok ${CMAKE_COMMAND} -S ${SOURCE} -B ${BINARY} ${options})
if(MODE STREQUAL "add_subdirectory")
  file(STRINGS "${BINARY}/CMakeCache.txt" build_type REGEX "^CMAKE_BUILD_TYPE:")
  if(NOT build_type MATCHES "^CMAKE_BUILD_TYPE:[A-Z]+=$")
    message(FATAL_ERROR "the consumer's build type was set by the tree it added: ${build_type}")
  endif()
endif()
run_step(ok ${CMAKE_COMMAND} --build ${BINARY})
run_step(ok ${BINARY}/fw)
file(SHA256 "${CURVES}" sha)
if(NOT out MATCHES "input_sha256 ${sha}")
  message(FATAL_ERROR "fw was not built with the table of ${CURVES} (sha256 ${sha}):\n${out}")
endif()
message(STATUS "C-only fw (${MODE}): its own table, sha256 ${sha}:\n${out}")
