# libFuzzer targets (clang only): configure a separate build with
#   CXX=clang++ cmake -S . -B build-fuzz -DTRACTION_FUZZ=ON
# or run scripts/fuzz, which does that and runs every target for a while.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "TRACTION_FUZZ needs clang (libFuzzer): CXX=clang++")
endif()

function(traction_fuzzer name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} traction_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

traction_fuzzer(fuzz_curves_csv traction::calib)
traction_fuzzer(fuzz_runtime traction::params)
traction_fuzzer(fuzz_field_data traction::calib)
target_compile_definitions(fuzz_field_data PRIVATE TRACTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
traction_fuzzer(fuzz_scenario traction::sim)
traction_fuzzer(fuzz_calibration_file traction::calib)
