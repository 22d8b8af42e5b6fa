# Test and benchmark support, not installed: the realistic-curves corpus,
# the dense multi-start reference for per-curve fits and the dense-grid true set-point.
# Eigen for the small least-squares solves of the reference.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
add_library(traction_test_corpus STATIC curve_corpus.cc reference_fit.cc true_setpoint.cc)
target_include_directories(traction_test_corpus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(traction_test_corpus
  PUBLIC traction::calib traction::fit
  PRIVATE Eigen3::Eigen fmt::fmt traction_warnings)
