# Header-only, heap-free, exception-free: what runs on the tractor's microcontroller.
add_library(traction_runtime INTERFACE)
add_library(traction::runtime ALIAS traction_runtime)
set_target_properties(traction_runtime PROPERTIES EXPORT_NAME runtime)
target_compile_features(traction_runtime INTERFACE cxx_std_17)
target_include_directories(traction_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
if(TRACTION_INSTALL)
  install(TARGETS traction_runtime EXPORT tractionRuntimeTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()

# The C interface (traction::c).
add_subdirectory(c)
