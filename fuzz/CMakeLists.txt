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
# The targets that read CSV: one line buffer of the CSV parser for the whole run, poisoned
# between readers (tests/sanitizer/csv_line_buffer.cc), else ASan's 6 MB of shadow per reader.
target_sources(fuzz_curves_csv PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer/csv_line_buffer.cc)
target_sources(fuzz_field_data PRIVATE ${PROJECT_SOURCE_DIR}/tests/sanitizer/csv_line_buffer.cc)
target_link_libraries(fuzz_field_data PRIVATE traction_source_paths)
traction_fuzzer(fuzz_scenario traction::sim)
traction_fuzzer(fuzz_calibration_file traction::calib)
