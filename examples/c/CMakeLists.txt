# The C example: a C99 program on the C interface (traction::c) and the table of
# data/soils.csv as plain C (traction_generate_params ... LANGUAGE C), and its C++
# reference on the C++ runtime and the committed table (traction::params). Their outputs
# must be equal byte for byte (tests/c_api.tests.cmake), on the host and, through
# scripts/check-c-firmware, on the emulated Cortex-M4F. The C table is made by this
# build's calibrate, so the example needs the whole tree (not TRACTION_RUNTIME_ONLY).
enable_language(C)

add_executable(traction_c_example host_main.c answers_c.c)
set_target_properties(traction_c_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(traction_c_example PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Werror -pedantic>)
# The same curves and options as the committed traction_params.hpp (the README's main job).
traction_generate_params(TARGET traction_c_example CURVES ${PROJECT_SOURCE_DIR}/data/soils.csv LANGUAGE C)

add_executable(traction_c_reference host_reference.cc answers_cpp.cc)
target_link_libraries(traction_c_reference PRIVATE traction::params traction_warnings)
target_compile_options(traction_c_reference PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-exceptions -fno-rtti -Werror>)
