# calibrate setpoint --calibration against the runtime compiled with the same table.
#   1. On the committed report (generated/traction_params.report.json), on the committed
#      header and with the built-in table, the set-point is to the last digit the one of
#      COMPILED, a program with generated/traction_params.hpp compiled in.
#   2. A report of the paper's model (made here from data/soils.csv; the committed table
#      is the linear model, the default's choice): setpoint answers for that model (model
#      two_exponential, d = 0, another set-point), to the last digit the answer of the
#      same program compiled here against that run's header.
#   cmake -DEXE=calibrate -DCOMPILED=compiled_setpoint -DPROGRAM=firmware_consumer.cc
#         -DCXX=c++ -DSOURCE=tree -DWORKDIR=dir -P check_calibration_file.cmake
cmake_minimum_required(VERSION 3.25)
file(REMOVE_RECURSE "${WORKDIR}")
file(MAKE_DIRECTORY "${WORKDIR}")
# The operating point firmware_consumer.cc looks up.
set(point --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04 --sigma 0.25)

include(${CMAKE_CURRENT_LIST_DIR}/run_step.cmake)

function(setpoint result)  # setpoint(var [--calibration FILE]) -> the JSON answer
  run_step(ok ${EXE} setpoint ${point} ${ARGN})
  set(${result} "${out}" PARENT_SCOPE)
endfunction()

setpoint(builtin)
string(JSON expected GET "${builtin}" setpoint)
run_step(ok ${COMPILED} ${expected})
message(STATUS "built-in table: set-point ${expected}, the compiled-in answer")
foreach(file generated/traction_params.report.json generated/traction_params.hpp)
  setpoint(answer --calibration ${SOURCE}/${file})
  string(JSON sp GET "${answer}" setpoint)
  if(NOT sp STREQUAL expected)
    message(FATAL_ERROR "--calibration ${file}: set-point ${sp}, the compiled-in one is ${expected}")
  endif()
  run_step(ok ${COMPILED} ${sp})
  message(STATUS "--calibration ${file}: ${sp}")
endforeach()

run_step(ok ${EXE} --curves ${SOURCE}/data/soils.csv --model two_exponential -q
    --out ${WORKDIR}/traction_params.hpp --report ${WORKDIR}/paper.json)
setpoint(paper --calibration ${WORKDIR}/paper.json)
string(JSON model GET "${paper}" family model)
string(JSON d GET "${paper}" params d)
string(JSON sp_paper GET "${paper}" setpoint)
if(NOT model STREQUAL "two_exponential" OR NOT d MATCHES "^0(\\.0)?$" OR sp_paper STREQUAL expected)
  message(FATAL_ERROR "the paper model's report did not answer for its model (model ${model}, d ${d}, "
                      "set-point ${sp_paper}):\n${paper}")
endif()
run_step(ok ${CXX} -std=c++17 -O2 -I${SOURCE}/runtime/include -I${WORKDIR} ${PROGRAM} -o ${WORKDIR}/paper_setpoint)
run_step(ok ${WORKDIR}/paper_setpoint ${sp_paper})
message(STATUS "paper model's report: d = ${d}, set-point ${sp_paper}, the answer of the runtime compiled with its header")
