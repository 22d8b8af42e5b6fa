# The embedded runtime's build rules as tests: each header compiles on its own, every
# entry point compiles for float and double without exceptions and RTTI under -Werror,
# misuse fails to compile with the intended message, and the firmware example runs
# natively and builds for a Cortex-M4F within its size budget.

set(runtime_dir ${PROJECT_SOURCE_DIR}/runtime/include/traction/runtime)
set(runtime_compile_dir ${CMAKE_CURRENT_SOURCE_DIR}/compile)
set(runtime_out ${CMAKE_CURRENT_BINARY_DIR}/runtime_compile)
file(MAKE_DIRECTORY ${runtime_out})

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(runtime_strict -std=c++17 -O2 -fno-exceptions -fno-rtti -Wall -Wextra -Wpedantic -Wshadow
      -Wconversion -Wno-sign-conversion -Wdouble-promotion -Werror
      -I${PROJECT_SOURCE_DIR}/runtime/include)

  # Each header is self-contained (includes what it uses).
  file(GLOB runtime_headers CONFIGURE_DEPENDS ${runtime_dir}/*.hpp)
  foreach(header IN LISTS runtime_headers)
    get_filename_component(name ${header} NAME_WE)
    set(probe ${runtime_out}/include_${name}.cc)
    file(CONFIGURE OUTPUT ${probe} CONTENT "#include <traction/runtime/${name}.hpp>\n")
    add_test(NAME runtime.header.${name}
             COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                     -fsyntax-only ${probe})
    set_tests_properties(runtime.header.${name} PROPERTIES LABELS compile)
  endforeach()

  add_test(NAME runtime.compile.float_double_no_exceptions
           COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                   -c ${runtime_compile_dir}/runtime_embedded.cc -o ${runtime_out}/embedded.o)
  add_test(NAME runtime.compile.misuse_control
           COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                   -c ${runtime_compile_dir}/runtime_misuse.cc -o ${runtime_out}/misuse.o)
  set_tests_properties(runtime.compile.float_double_no_exceptions runtime.compile.misuse_control
                       PROPERTIES LABELS compile)

  # A test passes only if the compiler prints the intended static_assert message (a
  # typo that fails to compile for another reason does not count).
  function(runtime_compile_fail name regex)
    add_test(NAME runtime.compile_fail.${name}
             COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} ${ARGN}
                     -fsyntax-only ${runtime_compile_dir}/runtime_misuse.cc)
    set_tests_properties(runtime.compile_fail.${name} PROPERTIES LABELS compile
                         PASS_REGULAR_EXPRESSION "${regex}")
  endfunction()
  set(generated_include -I${PROJECT_SOURCE_DIR}/generated)
  runtime_compile_fail(calibration_int "a Calibration holds real subparameters"
                       ${generated_include} -DMISUSE_INT_CALIBRATION)
  runtime_compile_fail(family_int "a (Family|Calibration) (is|holds)"
                       ${generated_include} -DMISUSE_INT_FAMILY)
  runtime_compile_fail(setpoint_int "optimal_setpoint works in float or double"
                       ${generated_include} -DMISUSE_INT_SETPOINT)
  runtime_compile_fail(supervisor_int "the supervisor works in float or double"
                       ${generated_include} -DMISUSE_INT_SUPERVISOR)
  runtime_compile_fail(schema_version "written for another schema version"
                       -I${runtime_compile_dir}/runtime_wrong_schema)
  runtime_compile_fail(fast_math "do not compile with -ffast-math"
                       ${generated_include} -ffast-math)
endif()

if(TARGET traction_firmware_example)
  add_test(NAME firmware.native COMMAND traction_firmware_example)
  set_tests_properties(firmware.native PROPERTIES LABELS firmware
                       PASS_REGULAR_EXPRESSION "PASS" FAIL_REGULAR_EXPRESSION "WRONG|FAIL")
endif()
add_test(NAME firmware.cortex_m4
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-firmware ${CMAKE_CURRENT_BINARY_DIR}/firmware-m4)
set_tests_properties(firmware.cortex_m4 PROPERTIES LABELS firmware SKIP_RETURN_CODE 77)
