# Few executables on purpose: Debian's Ceres links statically (~5 MB each), so all unit
# tests share one binary. Command-line behaviour is tested through the real
# `calibrate` executable (cli_*.cmake scripts), compile checks through try-compiles.
find_package(GTest REQUIRED)
# Independent references in the tests: Jacobians, Cholesky factors of covariances.
find_package(Eigen3 REQUIRED NO_MODULE)
include(GoogleTest)

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cc)
# The runtime's tests that need nothing but the runtime, in an executable of their own
# without Ceres: a change to a runtime header rebuilds them without the tools' libraries
# (scripts/mutate builds only this target for the runtime's mutations).
set(runtime_unit_sources butterworth estimator kalman runtime_exponential runtime_family runtime_lookup
                         runtime_setpoint_bounds runtime_supervisor runtime_supervisor_window runtime_terms
                         runtime_window_fit slip_tyre)
list(TRANSFORM runtime_unit_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/unit/)
list(TRANSFORM runtime_unit_sources APPEND _test.cc)
list(REMOVE_ITEM unit_sources ${runtime_unit_sources})
add_executable(traction_runtime_tests ${runtime_unit_sources})
target_link_libraries(traction_runtime_tests PRIVATE traction::params traction_warnings GTest::gtest GTest::gtest_main)
gtest_discover_tests(traction_runtime_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

add_executable(traction_tests ${unit_sources})
target_link_libraries(traction_tests PRIVATE traction::calib traction::fit traction::params traction::sim traction::c traction_test_corpus
                                             GTest::gtest GTest::gmock GTest::gtest_main Eigen3::Eigen traction_warnings)
# The crossing check's bound is tested against its all-pairs reference (calib/src).
target_include_directories(traction_tests PRIVATE ${PROJECT_SOURCE_DIR}/calib/src)
target_link_libraries(traction_tests PRIVATE traction_source_paths)
gtest_discover_tests(traction_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
# The CSV splitting test holds calib's line source to the parser's own reader: csv.h
# built as calib builds it (its reader classes must be the same in both).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/unit/csv_text_reader_test.cc PROPERTIES
  COMPILE_DEFINITIONS CSV_IO_NO_THREAD
  COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-truncation>)

# AddressSanitizer builds (scripts/sanitize): the programs that read CSV many times keep
# one line buffer of the CSV parser, poisoned between readers (sanitizer/csv_line_buffer.cc).
option(TRACTION_SANITIZER_LINE_BUFFER "ASan builds: one CSV line buffer per run in the tests and calibrate" OFF)
if(TRACTION_SANITIZER_LINE_BUFFER)
  target_sources(traction_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sanitizer/csv_line_buffer.cc)
  target_sources(calibrate PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/sanitizer/csv_line_buffer.cc)
endif()

# Further CTest entries (CLI runs, compile checks, consumer builds) live in cmake files
# next to this one, one per area.
file(GLOB test_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.tests.cmake)
foreach(script IN LISTS test_scripts)
  include(${script})
endforeach()
