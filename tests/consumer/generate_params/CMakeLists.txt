# A project that only makes a table: traction_generate_params(TARGET fw ${TRACTION_ARGS})
# on a stand-in traction::runtime, so that each configure-time check is tried without a
# compiler (run.cmake).
cmake_minimum_required(VERSION 3.25)
project(generate_params NONE)
add_library(traction_runtime_stand_in INTERFACE)
add_library(traction::runtime ALIAS traction_runtime_stand_in)
include(${TRACTION_CMAKE_DIR}/tractionGenerateParams.cmake)
add_library(fw INTERFACE)
traction_generate_params(TARGET fw ${TRACTION_ARGS})
