# The estimator headers (runtime/{slip,tyre,butterworth,estimator,kalman}.hpp) under the
# embedded rules: a host compile without exceptions and RTTI, and, when the ARM
# toolchain is installed, a Cortex-M4F compile of the float instantiation that must not
# promote to (software) double.
set(estimator_probe ${CMAKE_CURRENT_SOURCE_DIR}/compile/estimator_embedded.cc)
set(estimator_probe_flags -std=c++17 -O2 -fno-exceptions -fno-rtti -Wall -Wextra -Wpedantic
    -Wshadow -Wconversion -Wno-sign-conversion -Werror
    -I${PROJECT_SOURCE_DIR}/runtime/include -I${PROJECT_SOURCE_DIR}/generated)
add_test(NAME estimator.compile.host_no_exceptions
         COMMAND ${CMAKE_CXX_COMPILER} ${estimator_probe_flags} -c ${estimator_probe}
                 -o ${CMAKE_CURRENT_BINARY_DIR}/estimator_embedded_host.o)
set_tests_properties(estimator.compile.host_no_exceptions PROPERTIES LABELS compile)
find_program(TRACTION_ARM_GXX arm-none-eabi-g++)
if(TRACTION_ARM_GXX)
  add_test(NAME estimator.compile.cortex_m4f
           COMMAND ${TRACTION_ARM_GXX} ${estimator_probe_flags} -mcpu=cortex-m4 -mthumb
                   -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Wdouble-promotion -DPROBE_FLOAT_ONLY
                   -c ${estimator_probe} -o ${CMAKE_CURRENT_BINARY_DIR}/estimator_embedded_m4f.o)
  set_tests_properties(estimator.compile.cortex_m4f PROPERTIES LABELS compile)
endif()
