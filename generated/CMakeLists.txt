# The calibration compiled into the controller, as written by `calibrate --curves`.
add_library(traction_params INTERFACE)
add_library(traction::params ALIAS traction_params)
set_target_properties(traction_params PROPERTIES EXPORT_NAME params)
target_include_directories(traction_params INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/traction/generated>)
if(TRACTION_INSTALL)
  install(TARGETS traction_params EXPORT tractionTargets)
  install(FILES traction_params.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/traction/generated)
endif()
