# One executable, `calibrate`, with subcommands. CLI11 is used in calibrate.cc only;
# each subcommand's work lives in its own cmd_*.cc behind cli/commands.hpp.
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

# The built-in table (the family a subcommand uses without --calibration) is the text of
# the header the firmware compiles in, carried as data and read at run time by the
# strict header reader (calib/calibration_file.hpp): calibrate never compiles that
# header, so it builds, and regenerates it, whatever schema the header has.
set(builtin_header ${TRACTION_PARAMS_DIR}/traction_params.hpp)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/builtin_table.cc
  COMMAND ${CMAKE_COMMAND} -DINPUT=${builtin_header} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/builtin_table.cc
          -DNAME=builtin_table_text -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${builtin_header} ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding ${builtin_header} as calibrate's built-in table"
  VERBATIM)

add_executable(calibrate
  calibrate.cc
  calibration_source.cc
  cmd_calibrate.cc
  cmd_reference.cc
  cmd_field.cc
  cmd_setpoint.cc
  cmd_simulate.cc
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_table.cc)
add_executable(traction::calibrate ALIAS calibrate)
target_compile_definitions(calibrate PRIVATE TRACTION_VERSION="${PROJECT_VERSION}")
target_link_libraries(calibrate PRIVATE traction::calib traction::runtime traction::sim CLI11::CLI11 fmt::fmt
                                        $<BUILD_INTERFACE:traction_warnings>)
if(TRACTION_INSTALL)
  install(TARGETS calibrate EXPORT tractionCalibrateTargets)
endif()
