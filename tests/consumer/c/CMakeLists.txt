# A C-only firmware project (project(fw C), C99): the C interface traction::c and its
# own table as plain C (traction_generate_params ... LANGUAGE C), through the source
# tree (add_subdirectory, runtime only, calibrate given as TRACTION_CALIBRATE_EXECUTABLE)
# or the installed package (find_package(traction COMPONENTS runtime calibrate)).
cmake_minimum_required(VERSION 3.25)
project(fw C)

if(TRACTION_CONSUMER_MODE STREQUAL "add_subdirectory")
  set(TRACTION_RUNTIME_ONLY ON CACHE BOOL "" FORCE)
  set(build_type_before "$CACHE{CMAKE_BUILD_TYPE}")
  add_subdirectory(${TRACTION_SOURCE_DIR} traction)
  # The build type is this project's: the tree added must not set it.
  if(NOT "$CACHE{CMAKE_BUILD_TYPE}" STREQUAL "${build_type_before}" OR NOT "${CMAKE_BUILD_TYPE}" STREQUAL "${build_type_before}")
    message(FATAL_ERROR "add_subdirectory(traction) changed CMAKE_BUILD_TYPE from '${build_type_before}' to "
                        "'${CMAKE_BUILD_TYPE}'")
  endif()
elseif(TRACTION_CONSUMER_MODE STREQUAL "find_package")
  find_package(traction 0.1 REQUIRED COMPONENTS runtime calibrate)
else()
  message(FATAL_ERROR "set TRACTION_CONSUMER_MODE to add_subdirectory or find_package")
endif()
get_property(languages GLOBAL PROPERTY ENABLED_LANGUAGES)
message(STATUS "fw: languages enabled here: ${languages}")

add_executable(fw fw.c)
set_target_properties(fw PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(fw PRIVATE -Wall -Wextra -Werror -pedantic)
traction_generate_params(TARGET fw CURVES ${TRACTION_CONSUMER_CURVES} LANGUAGE C)
