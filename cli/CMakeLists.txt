# One executable, `calibrate`, with subcommands. CLI11 is used in calibrate.cc only;
# each subcommand's work lives in its own cmd_*.cc behind cli/commands.hpp.
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

add_executable(calibrate
  calibrate.cc
  cmd_calibrate.cc
  cmd_reference.cc
  cmd_field.cc
  cmd_setpoint.cc
  cmd_simulate.cc)
target_link_libraries(calibrate PRIVATE traction::calib traction::runtime traction::sim CLI11::CLI11 fmt::fmt
                                        $<BUILD_INTERFACE:traction_warnings>)
if(TRACTION_INSTALL)
  install(TARGETS calibrate EXPORT tractionTargets)
endif()
