# One executable, `calibrate`, with subcommands. CLI11 is used in calibrate.cc only;
# each subcommand's work lives in its own cmd_*.cc behind cli/commands.hpp.
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

# Everything of calibrate but its built-in table, compiled once.
add_library(calibrate_cli OBJECT
  calibrate.cc
  calibration_source.cc
  cmd_calibrate.cc
  cmd_reference.cc
  cmd_eval.cc
  cmd_field.cc
  cmd_setpoint.cc
  cmd_setpoint_plots.cc
  cmd_simulate.cc)
target_link_libraries(calibrate_cli
  PUBLIC traction::io traction::calib traction::runtime traction::sim CLI11::CLI11 fmt::fmt
  PRIVATE $<BUILD_INTERFACE:traction_warnings>)

# traction_calibrate_executable(NAME HEADER): calibrate with HEADER as its built-in table
# (the family a subcommand uses without --calibration). The table is the text of the
# header, carried as data (cmake/embed_text.cmake) and read at run time by the strict
# header reader (calib/calibration_file.hpp): calibrate never compiles the header, so it
# builds, and regenerates it, whatever schema the header has (calib.schema_change_rebuild
# builds one with a header of another schema).
function(traction_calibrate_executable name header)
  set(table ${CMAKE_CURRENT_BINARY_DIR}/${name}_builtin_table.cc)
  add_custom_command(
    OUTPUT ${table}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${header} -DOUTPUT=${table} -DNAME=builtin_table_text
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
    DEPENDS ${header} ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
    COMMENT "Embedding ${header} as the built-in table of ${name}"
    VERBATIM)
  add_executable(${name} ${table})
  target_link_libraries(${name} PRIVATE calibrate_cli)
  # Start-up: the archives of Ceres's dependencies instead of 20 shared libraries to load.
  set_target_properties(${name} PROPERTIES TRACTION_STATIC_LINK ${TRACTION_STATIC_TOOL})
endfunction()

traction_calibrate_executable(calibrate ${TRACTION_PARAMS_DIR}/traction_params.hpp)
add_executable(traction::calibrate ALIAS calibrate)
if(TRACTION_INSTALL)
  install(TARGETS calibrate EXPORT tractionCalibrateTargets)
endif()
