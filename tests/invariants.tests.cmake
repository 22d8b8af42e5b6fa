# The runtime's output invariants under 10^7 random inputs; a small program of its own
# (header-only runtime, no Ceres), built with the embedded flags.
add_executable(runtime_invariants ${CMAKE_CURRENT_SOURCE_DIR}/invariants/runtime_invariants.cc)
target_link_libraries(runtime_invariants PRIVATE traction::params traction_warnings)
target_compile_options(runtime_invariants PRIVATE -fno-exceptions -fno-rtti)
add_test(NAME runtime_invariants_1e7 COMMAND runtime_invariants 10000000)
set_tests_properties(runtime_invariants_1e7 PROPERTIES LABELS invariants)
