# scripts/fuzz can fail: a libFuzzer target that crashes on purpose makes it exit non-zero
# (a pipeline that ends in `|| true` would hide the crash), a clean one passes.
find_program(TRACTION_CLANGXX clang++)
find_program(TRACTION_BASH bash)
if(TRACTION_CLANGXX AND TRACTION_BASH)
  add_test(NAME fuzz_script_fails_on_a_crashing_target
           COMMAND ${TRACTION_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_script/check.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/fuzz_script)
  set_tests_properties(fuzz_script_fails_on_a_crashing_target PROPERTIES LABELS ci TIMEOUT 120)
endif()
