# The AddressSanitizer builds' shared CSV line buffer (sanitizer/csv_line_buffer.cc):
# compiled here with clang's ASan, it must keep the report of a line used after its
# reader and share the buffer only between readers that do not overlap.
find_program(TRACTION_CLANGXX clang++)
find_program(TRACTION_BASH bash)
if(TRACTION_CLANGXX AND TRACTION_BASH)
  add_test(NAME sanitizer_line_buffer_keeps_the_use_after_free_report
           COMMAND ${TRACTION_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/sanitizer/check.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/sanitizer_line_buffer)
  set_tests_properties(sanitizer_line_buffer_keeps_the_use_after_free_report PROPERTIES LABELS ci TIMEOUT 600)
endif()
