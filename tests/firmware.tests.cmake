# The firmware example (examples/firmware): natively, built for a Cortex-M4F within its
# code, state and stack budgets, and run on the emulated Cortex-M4F (qemu's
# netduinoplus2, an STM32F405) against the host's float and double builds. The ARM
# steps are skipped (CTest skip code 77) without arm-none-eabi-g++ or qemu-system-arm.

if(TARGET traction_firmware_example)
  add_test(NAME firmware.native COMMAND traction_firmware_example)
  set_tests_properties(firmware.native PROPERTIES LABELS firmware
                       PASS_REGULAR_EXPRESSION "PASS" FAIL_REGULAR_EXPRESSION "WRONG|FAIL")
endif()

set(firmware_dir ${CMAKE_CURRENT_BINARY_DIR}/firmware-m4)
add_test(NAME firmware.cortex_m4 COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-firmware ${firmware_dir})
# The images compile in the build's table (TRACTION_PARAMS_DIR), as the host checker does.
set_tests_properties(firmware.cortex_m4 PROPERTIES LABELS firmware SKIP_RETURN_CODE 77
                     FIXTURES_SETUP firmware_images ENVIRONMENT "TRACTION_PARAMS_DIR=${TRACTION_PARAMS_DIR}")

# The same limits for the other curve model's table of data/soils.csv (calibrate writes
# it), so that switching the shipped model cannot break them unseen.
if(TARGET calibrate)
  add_test(NAME firmware.cortex_m4.other_models
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/firmware-models $<TARGET_FILE:calibrate>
                   ${CMAKE_CURRENT_BINARY_DIR}/firmware-models ${TRACTION_PARAMS_DIR})
  set_tests_properties(firmware.cortex_m4.other_models PROPERTIES LABELS firmware SKIP_RETURN_CODE 77
                       PASS_REGULAR_EXPRESSION "firmware-models: PASS" TIMEOUT 300)
endif()

if(TARGET traction_firmware_check)
  set(run_qemu ${PROJECT_SOURCE_DIR}/scripts/run-firmware-qemu)
  # The example's scenario on the target against the host's float build.
  add_test(NAME firmware.qemu.scenario
           COMMAND ${run_qemu} ${firmware_dir}/traction_firmware_example.elf ${firmware_dir}/scenario.out
                   $<TARGET_FILE:traction_firmware_check> scenario ${firmware_dir}/scenario.out)
  # The counter check, the instruction counts and stack of every step, and 4000
  # look-ups + set-points in float on the target against double on the host.
  add_test(NAME firmware.qemu.target_tests
           COMMAND ${run_qemu} ${firmware_dir}/traction_firmware_tests.elf ${firmware_dir}/tests.out
                   $<TARGET_FILE:traction_firmware_check> tests ${firmware_dir}/tests.out
                   ${firmware_dir}/stack-bound.txt)
  set_tests_properties(firmware.qemu.scenario firmware.qemu.target_tests PROPERTIES
                       LABELS firmware SKIP_RETURN_CODE 77 FIXTURES_REQUIRED firmware_images
                       PASS_REGULAR_EXPRESSION "PASS" FAIL_REGULAR_EXPRESSION "FAIL" TIMEOUT 120)
endif()
