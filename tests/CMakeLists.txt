# Few executables on purpose: Debian's Ceres links statically (~5 MB each), so all unit
# tests share one binary. Command-line behaviour is tested through the real
# `calibrate` executable (cli_*.cmake scripts), compile checks through try-compiles.
find_package(GTest REQUIRED)
# Independent references in the tests: Jacobians, Cholesky factors of covariances.
find_package(Eigen3 REQUIRED NO_MODULE)
include(GoogleTest)

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cc)
add_executable(traction_tests ${unit_sources})
target_link_libraries(traction_tests PRIVATE traction::calib traction::fit traction::params traction::sim traction::c traction_test_corpus
                                             GTest::gtest GTest::gmock GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(traction_tests PRIVATE
  TRACTION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TRACTION_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(traction_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Further CTest entries (CLI runs, compile checks, consumer builds) live in cmake files
# next to this one, one per area.
file(GLOB test_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.tests.cmake)
foreach(script IN LISTS test_scripts)
  include(${script})
endforeach()
