# The C interface (runtime/include/traction/c/traction.h): the C example (examples/c, a
# C99 program compiled with -std=c99 -Wall -Wextra -Werror -pedantic) against its C++
# reference on the C++ runtime, byte for byte (every float as its bits): natively, and
# built for the Cortex-M4F (scripts/check-c-firmware) and run on qemu. Each output must
# also hold what a working run holds: at least 80 set-points of the sweep's 240 look-ups
# (the others are outside the family), supervisor updates, and a valid last estimate.
# The ARM steps are skipped (77) without the ARM toolchain or qemu.
if(NOT TARGET traction_c_example)
  return()
endif()
set(c_api_dir ${CMAKE_CURRENT_BINARY_DIR}/c_api)
file(MAKE_DIRECTORY ${c_api_dir})
# What a complete output holds (the counts the sweep of examples/c/answers.h gives).
set(c_api_complete "test $(grep -c '^setpoint 00000000' \"$1\") -ge 80 && grep -q '^supervisor .* 00000001 00000000 00000001$' \"$1\" && tail -n 1 \"$1\" | grep -q '^estimate 00000000 '")
add_test(NAME c_api.host_equals_cpp
         COMMAND sh -c "complete() { ${c_api_complete}; }; \"$0\" > c.out && \"$1\" > cpp.out && cmp c.out cpp.out && complete c.out"
                 $<TARGET_FILE:traction_c_example> $<TARGET_FILE:traction_c_reference>
         WORKING_DIRECTORY ${c_api_dir})
set_tests_properties(c_api.host_equals_cpp PROPERTIES LABELS c_api)

set(c_api_m4 ${c_api_dir}/m4)
add_test(NAME c_api.cortex_m4
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-c-firmware ${c_api_m4}
                 ${CMAKE_BINARY_DIR}/examples/c/traction_params/traction_c_example ${TRACTION_PARAMS_DIR})
set_tests_properties(c_api.cortex_m4 PROPERTIES LABELS "c_api;firmware" SKIP_RETURN_CODE 77
                     FIXTURES_SETUP c_api_images)
add_test(NAME c_api.qemu_equals_cpp
         COMMAND sh -c "complete() { ${c_api_complete}; }; \"$0\" \"$1\"/traction_c_example.elf \"$1\"/c.out && \"$0\" \"$1\"/traction_c_reference.elf \"$1\"/cpp.out && cmp \"$1\"/c.out \"$1\"/cpp.out && complete \"$1\"/c.out"
                 ${PROJECT_SOURCE_DIR}/scripts/run-firmware-qemu ${c_api_m4})
set_tests_properties(c_api.qemu_equals_cpp PROPERTIES LABELS "c_api;firmware" SKIP_RETURN_CODE 77
                     FIXTURES_REQUIRED c_api_images TIMEOUT 120)
