# A firmware-style program that uses nothing but runtime/ and the generated header.
# Natively it is built and run as the CTest test `firmware.native`; for the Cortex-M4
# build, with its symbol check and size report, see scripts/check-firmware (CTest test
# `firmware.cortex_m4`).
add_executable(traction_firmware_example host_main.cc)
target_link_libraries(traction_firmware_example PRIVATE traction::params traction_warnings)
target_compile_options(traction_firmware_example PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-exceptions -fno-rtti -Werror>)

# The host side of the runs on the emulated Cortex-M4F (scripts/run-firmware-qemu):
# compares what the target images print with the host's float and double builds.
add_executable(traction_firmware_check host_check.cc)
target_link_libraries(traction_firmware_check PRIVATE traction::params traction_warnings)
target_compile_options(traction_firmware_check PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-exceptions -fno-rtti -Werror>)
