# The file library of the tools: the output transaction and bounded input reading
# (atomic_file), input errors with file and line, number text, JSON reading, figures
# (gnuplot), SHA-256 and the provenance of a run. It includes nothing of the project.
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
# Nettle: SHA-256 of the inputs (it ships a pkg-config file, no CMake package).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TRACTION_NETTLE REQUIRED IMPORTED_TARGET nettle)

add_library(traction_io STATIC
  src/errors.cc
  src/number.cc
  src/atomic_file.cc
  src/json_reader.cc
  src/plot.cc
  src/sha256.cc
  src/provenance.cc
  ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
add_library(traction::io ALIAS traction_io)
# The version and `git describe`, rewritten at every build when they change.
add_custom_target(traction_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/version.cc -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/version.cc
  COMMENT "version and git describe"
  VERBATIM)
add_dependencies(traction_io traction_version)
set_target_properties(traction_io PROPERTIES EXPORT_NAME io)
target_include_directories(traction_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(traction_io
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt PkgConfig::TRACTION_NETTLE $<BUILD_INTERFACE:traction_warnings>)
if(TRACTION_INSTALL)
  install(TARGETS traction_io EXPORT tractionFitTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()
