cmake_minimum_required(VERSION 3.25)
project(traction VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Optimal traction control: offline calibration and embedded runtime")

# Data flow of the tree: data/ -> fit/ -> calib/ -> generated/ -> runtime/ -> examples/.
# runtime/ and generated/ are header-only and need nothing but a C++17 compiler, so a
# firmware project can add_subdirectory() this tree with TRACTION_RUNTIME_ONLY=ON.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Release unless told otherwise, only when this tree is the project: added to another
# project, its build type is that project's to choose.
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(is_top_level ${PROJECT_IS_TOP_LEVEL})
option(TRACTION_RUNTIME_ONLY "Only the header-only runtime and generated parameters (no Ceres/NLopt)" OFF)
option(TRACTION_BUILD_TESTS "Build the tests" ${is_top_level})
option(TRACTION_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${is_top_level})
option(TRACTION_INSTALL "Generate the install and export rules" ${is_top_level})
option(TRACTION_BUILD_EXAMPLES "Build the firmware example (examples/)" ${is_top_level})
option(TRACTION_FUZZ "Build the libFuzzer targets in fuzz/ (clang; instruments everything)" OFF)
option(TRACTION_WERROR "Treat the project's warnings as errors (CI turns it on)" OFF)
option(TRACTION_STATIC_TOOL "Link the calibrate executable against the static archives of Ceres's dependencies (cmake/tractionStaticLink.cmake)" ON)

# The Python module (python/) needs an interpreter with numpy, its headers and pybind11:
# on by default at top level when they are found. The first python3 on PATH may lack
# numpy (a pyenv build); Debian's /usr/bin/python3 is taken then.
if(NOT TRACTION_RUNTIME_ONLY AND NOT DEFINED Python3_EXECUTABLE)
  find_program(traction_python3 python3)
  foreach(candidate IN ITEMS ${traction_python3} /usr/bin/python3)
    execute_process(COMMAND ${candidate} -c "import numpy" RESULT_VARIABLE no_numpy OUTPUT_QUIET ERROR_QUIET)
    if(no_numpy EQUAL 0)
      set(Python3_EXECUTABLE ${candidate} CACHE FILEPATH "The interpreter of the Python module and its tests")
      break()
    endif()
  endforeach()
endif()
set(traction_python_default OFF)
if(is_top_level AND NOT TRACTION_RUNTIME_ONLY)
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(traction_python_default ON)
  else()
    message(STATUS "traction: no Python module (python3 with numpy and its headers, and pybind11, not all found: "
                   "scripts/install-deps installs them)")
  endif()
endif()
option(TRACTION_PYTHON "Build the Python module `traction` (python/)" ${traction_python_default})

include(GNUInstallDirs)

if(TRACTION_FUZZ)
  # Coverage instrumentation and sanitizers for every target, so the fuzzers see into
  # the libraries; fuzz/ links the libFuzzer driver itself.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

add_library(traction_warnings INTERFACE)
target_compile_options(traction_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<BOOL:${TRACTION_WERROR}>:-Werror>)

# TRACTION_SOURCE_DIR and TRACTION_TEST_DATA_DIR for the tests, benchmarks and fuzz
# targets, in a header rather than on every command line of those targets.
configure_file(cmake/traction_source_paths.hpp.in ${PROJECT_BINARY_DIR}/source_paths/traction_source_paths.hpp @ONLY)
add_library(traction_source_paths INTERFACE)
target_include_directories(traction_source_paths INTERFACE ${PROJECT_BINARY_DIR}/source_paths)

add_subdirectory(generated)
add_subdirectory(runtime)

if(NOT TRACTION_RUNTIME_ONLY)
  add_subdirectory(io)
  add_subdirectory(fit)
  add_subdirectory(calib)
  add_subdirectory(sim)
  add_subdirectory(cli)
endif()

# traction_generate_params(): a project that adds this tree builds its own table (and
# so do the examples).
include(cmake/tractionGenerateParams.cmake)

if(TRACTION_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# The realistic-curves corpus and the references tests and benchmarks measure against
# (tests/corpus/, a static library that is not installed).
if((TRACTION_BUILD_TESTS OR TRACTION_BUILD_BENCHMARKS) AND NOT TRACTION_RUNTIME_ONLY)
  add_subdirectory(tests/corpus)
endif()
if(TRACTION_BUILD_TESTS AND NOT TRACTION_RUNTIME_ONLY)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TRACTION_PYTHON AND NOT TRACTION_RUNTIME_ONLY)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  find_package(pybind11 CONFIG REQUIRED)
  add_subdirectory(python)
endif()
if(TRACTION_BUILD_BENCHMARKS AND NOT TRACTION_RUNTIME_ONLY)
  add_subdirectory(bench)
endif()
if(TRACTION_FUZZ)
  add_subdirectory(fuzz)
endif()

if(TRACTION_INSTALL)
  include(CMakePackageConfigHelpers)
  set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/traction)
  # One export set per component (cmake/tractionConfig.cmake.in): a runtime-only consumer
  # loads no file that names Ceres or NLopt.
  install(EXPORT tractionRuntimeTargets NAMESPACE traction:: DESTINATION ${config_dir})
  if(NOT TRACTION_RUNTIME_ONLY)
    install(EXPORT tractionFitTargets NAMESPACE traction:: DESTINATION ${config_dir})
    install(EXPORT tractionCalibrateTargets NAMESPACE traction:: DESTINATION ${config_dir})
  endif()
  configure_package_config_file(cmake/tractionConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/tractionConfig.cmake INSTALL_DESTINATION ${config_dir})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tractionConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tractionConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/tractionConfigVersion.cmake
                cmake/tractionGenerateParams.cmake
          DESTINATION ${config_dir})
endif()
