# traction::params: the calibration compiled into the controller, as written by
# `calibrate --curves`, with the runtime that reads it (generated_calibration.hpp). Only
# code that embeds the compiled-in family links it (firmware, tests of that family);
# the tools read any table at run time instead (calib/calibration_file.hpp).
set(TRACTION_PARAMS_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE PATH
    "Directory of the traction_params.hpp that traction::params compiles in and calibrate carries as its built-in table")
add_library(traction_params INTERFACE)
add_library(traction::params ALIAS traction_params)
set_target_properties(traction_params PROPERTIES EXPORT_NAME params)
target_include_directories(traction_params INTERFACE
  $<BUILD_INTERFACE:${TRACTION_PARAMS_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/traction/generated>)
target_link_libraries(traction_params INTERFACE traction_runtime)
if(TRACTION_INSTALL)
  install(TARGETS traction_params EXPORT tractionRuntimeTargets)
  install(FILES ${TRACTION_PARAMS_DIR}/traction_params.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traction/generated)
endif()
