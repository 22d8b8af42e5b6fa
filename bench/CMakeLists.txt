# Google Benchmark programs. Run: ./build/bench/traction_bench (see docs/performance.md for figures).
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
add_executable(traction_bench ${bench_sources})
target_link_libraries(traction_bench PRIVATE traction::calib traction::fit traction::params traction::sim
                                             benchmark::benchmark benchmark::benchmark_main traction_warnings)
# CalibScaleCrossings times calib's internal crossing search (calib/src).
target_include_directories(traction_bench PRIVATE ${PROJECT_SOURCE_DIR}/calib/src)
target_link_libraries(traction_bench PRIVATE traction_source_paths)

# Not a timing benchmark: set-point accuracy of each calibration method on held-out soils.
find_package(fmt REQUIRED)
add_executable(setpoint_accuracy setpoint_accuracy.cc)
target_link_libraries(setpoint_accuracy PRIVATE traction::calib traction::runtime traction_test_corpus fmt::fmt traction_warnings)
target_link_libraries(setpoint_accuracy PRIVATE traction_source_paths)

# Not a timing benchmark: calibration of realistic curve sets (tests/corpus/) against
# independent references. A small fixed sample runs in CTest with --check.
add_executable(calibration_robustness calibration_robustness.cc)
target_link_libraries(calibration_robustness PRIVATE traction::calib traction::runtime traction_test_corpus fmt::fmt traction_warnings)
if(TRACTION_BUILD_TESTS)
  add_test(NAME bench.calibration_robustness_sample
           COMMAND calibration_robustness --sets 12 --seed 20261216 --check
                   --out-dir ${CMAKE_CURRENT_BINARY_DIR}/calibration_robustness_sample)
  set_tests_properties(bench.calibration_robustness_sample PROPERTIES LABELS robustness TIMEOUT 120)
endif()

# Not a timing benchmark: the delta-kappa sensitivity study over step, ramp and patchy
# soil schedules, single point against window identification (sweep.csv, sweep.png).
add_executable(dkappa_sweep dkappa_sweep.cc)
target_link_libraries(dkappa_sweep PRIVATE traction::calib traction::sim traction::runtime fmt::fmt traction_warnings)

# Not a timing benchmark: the closed loop on tyre-soil plants (ASABE D497, Wismer-Luth)
# against each plant's own optimum (docs/online.md; study.csv, study.png).
add_executable(closed_loop_study closed_loop_study.cc)
target_link_libraries(closed_loop_study PRIVATE traction::calib traction::sim traction::params traction::runtime fmt::fmt traction_warnings)

# Look-up + set-point against the paper's methods, paired rounds on the same points; the
# linker's --wrap counts the double paths' exp and log calls (runtime_ratio.cc); without
# the builtins gcc takes them for functions that touch no global, and the counts are lost.
add_executable(runtime_ratio runtime_ratio.cc)
target_link_libraries(runtime_ratio PRIVATE traction::calib traction::params traction_warnings)
target_compile_options(runtime_ratio PRIVATE -fno-builtin-exp -fno-builtin-log)
target_link_options(runtime_ratio PRIVATE -Wl,--wrap=exp,--wrap=log)
