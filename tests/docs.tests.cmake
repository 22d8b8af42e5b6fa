# The runnable examples of README.md and docs/*.md (```sh runnable, ```cpp runnable).
add_test(NAME docs.runnable_blocks
         COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DCALIBRATE=$<TARGET_FILE:calibrate>
                 -DCXX=${CMAKE_CXX_COMPILER} -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR}/doc_blocks -DMIN_BLOCKS=6
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_doc_blocks.cmake)
set_tests_properties(docs.runnable_blocks PROPERTIES LABELS docs)
