# A firmware project that regenerates its own table (traction_generate_params) from its
# own CSV, builds, and runs; then edits the CSV and builds again, which must calibrate
# again. Checked each time: the program's table is the one made from this CSV (its input
# hash), and its set-point is the double `calibrate setpoint --calibration` gives on the
# same header. In firmware mode a touched calibrate must make the table again as well.
#   cmake -DMODE=firmware|add_subdirectory -DSOURCE=tests/consumer -DBINARY=dir
#         -DCURVES=file.csv -DCALIBRATE=path/to/calibrate -DGENERATOR=... [-DPREFIX=install]
#         [-DTRACTION_SOURCE_DIR=tree] [-DDISABLE=Ceres,NLopt,...] -P run_firmware_consumer.cmake
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${BINARY}")
file(MAKE_DIRECTORY "${BINARY}")
set(curves "${BINARY}/curves.csv")
file(COPY_FILE "${CURVES}" "${curves}")
set(build "${BINARY}/build")

set(options -DTRACTION_CONSUMER_MODE=${MODE} -DTRACTION_CONSUMER_CURVES=${curves} -DCMAKE_BUILD_TYPE=Release)
if(MODE STREQUAL "firmware")
  list(APPEND options -DCMAKE_PREFIX_PATH=${PREFIX})
else()
  list(APPEND options -DTRACTION_SOURCE_DIR=${TRACTION_SOURCE_DIR} -DTRACTION_CALIBRATE_EXECUTABLE=${CALIBRATE})
endif()
string(REPLACE "," ";" DISABLE "${DISABLE}")
foreach(p IN LISTS DISABLE)
  list(APPEND options -DCMAKE_DISABLE_FIND_PACKAGE_${p}=ON)
endforeach()

include(${CMAKE_CURRENT_LIST_DIR}/../run_step.cmake)

function(check_table)
  run_step(ok ${CMAKE_COMMAND} --build ${build})
  set(header "${build}/traction_params/consumer_fw/traction_params.hpp")
  run_step(ok ${CALIBRATE} setpoint --calibration ${header} --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04 --sigma 0.25)
  string(JSON expected GET "${out}" setpoint)
  run_step(ok ${build}/consumer_fw ${expected})
  file(SHA256 "${curves}" sha)
  if(NOT out MATCHES "input_sha256 ${sha}")
    message(FATAL_ERROR "consumer_fw was not built with the table of ${curves} (sha256 ${sha}):\n${out}")
  endif()
  message(STATUS "consumer_fw: table of sha256 ${sha}, set-point ${expected} as calibrate says")
endfunction()

run_step(ok ${CMAKE_COMMAND} -S ${SOURCE} -B ${build} -G ${GENERATOR} ${options})
check_table()
file(APPEND "${curves}" "# edited: the next build must calibrate again\n")
check_table()

if(MODE STREQUAL "firmware")
  # A new calibrate (here: the installed one touched) makes the table again, too.
  set(header "${build}/traction_params/consumer_fw/traction_params.hpp")
  file(TIMESTAMP "${header}" before "%s")
  run_step(ok ${CMAKE_COMMAND} -E sleep 1.1)
  file(TOUCH "${PREFIX}/bin/calibrate")
  run_step(ok ${CMAKE_COMMAND} --build ${build})
  file(TIMESTAMP "${header}" after "%s")
  if(after STREQUAL before)
    message(FATAL_ERROR "a new calibrate did not make the table again")
  endif()
  message(STATUS "a new calibrate made the table again")
endif()

if(MODE STREQUAL "add_subdirectory")
  # TRACTION_RUNTIME_ONLY adds nothing to the consumer's `all`: no example, no tool.
  file(GLOB_RECURSE extra "${build}/traction/*traction_firmware*" "${build}/traction/*calibrate")
  list(FILTER extra EXCLUDE REGEX "CMakeFiles")
  if(extra)
    message(FATAL_ERROR "add_subdirectory built more than the runtime: ${extra}")
  endif()
endif()
