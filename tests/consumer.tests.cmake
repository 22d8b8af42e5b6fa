# Consumer builds: the exported package (install + find_package) and add_subdirectory.
set(consumer_src ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
set(consumer_bin ${CMAKE_CURRENT_BINARY_DIR}/consumer)
# What a machine without the fitting libraries lacks: the runtime and the table's
# regeneration must build without them.
set(consumer_no_fit_packages Ceres NLopt fmt PkgConfig nlohmann_json Eigen3 CLI11)

add_test(NAME consumer.install
         COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${consumer_bin}/prefix)
set_tests_properties(consumer.install PROPERTIES FIXTURES_SETUP traction_installed LABELS consumer)

add_test(NAME consumer.find_package
         COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer_src} ${consumer_bin}/find_package
                 --build-generator ${CMAKE_GENERATOR}
                 --build-options -DTRACTION_CONSUMER_MODE=find_package
                                 -DCMAKE_PREFIX_PATH=${consumer_bin}/prefix -DCMAKE_BUILD_TYPE=Release
                 --test-command ${CMAKE_COMMAND} -E chdir ${consumer_bin}/find_package
                                sh -c "./consumer_fit && ./consumer_runtime")
set_tests_properties(consumer.find_package PROPERTIES FIXTURES_REQUIRED traction_installed LABELS consumer)

list(JOIN consumer_no_fit_packages "," no_fit_list)  # add_test would split a ';' list
list(TRANSFORM consumer_no_fit_packages PREPEND -DCMAKE_DISABLE_FIND_PACKAGE_ OUTPUT_VARIABLE no_fit_options)
list(TRANSFORM no_fit_options APPEND =ON)
add_test(NAME consumer.runtime_only
         COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer_src} ${consumer_bin}/runtime_only
                 --build-generator ${CMAKE_GENERATOR}
                 --build-options -DTRACTION_CONSUMER_MODE=runtime_only ${no_fit_options}
                                 -DCMAKE_PREFIX_PATH=${consumer_bin}/prefix -DCMAKE_BUILD_TYPE=Release
                 --test-command ${consumer_bin}/runtime_only/consumer_runtime)
set_tests_properties(consumer.runtime_only PROPERTIES FIXTURES_REQUIRED traction_installed LABELS consumer)

# A firmware project with its own curves (not data/soils.csv: Brixius curves of other
# mobility numbers, tests/consumer/my_soils.csv), its table made by its own build.
add_test(NAME consumer.firmware_find_package
         COMMAND ${CMAKE_COMMAND} -DMODE=firmware -DSOURCE=${consumer_src} -DBINARY=${consumer_bin}/firmware
                 -DCURVES=${consumer_src}/my_soils.csv -DCALIBRATE=$<TARGET_FILE:calibrate>
                 -DGENERATOR=${CMAKE_GENERATOR} -DPREFIX=${consumer_bin}/prefix
                 -DDISABLE=${no_fit_list}
                 -P ${consumer_src}/run_firmware_consumer.cmake)
set_tests_properties(consumer.firmware_find_package PROPERTIES FIXTURES_REQUIRED traction_installed LABELS consumer)

add_test(NAME consumer.firmware_add_subdirectory
         COMMAND ${CMAKE_COMMAND} -DMODE=add_subdirectory -DSOURCE=${consumer_src}
                 -DBINARY=${consumer_bin}/add_subdirectory -DCURVES=${consumer_src}/my_soils.csv
                 -DCALIBRATE=$<TARGET_FILE:calibrate> -DGENERATOR=${CMAKE_GENERATOR}
                 -DTRACTION_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DDISABLE=${no_fit_list}
                 -P ${consumer_src}/run_firmware_consumer.cmake)
set_tests_properties(consumer.firmware_add_subdirectory PROPERTIES LABELS consumer)

# traction_generate_params: every argument checked at configure time, and the same
# header from two build trees (and from calibrate by hand).
add_test(NAME consumer.generate_params
         COMMAND ${CMAKE_COMMAND} -DCALIBRATE=$<TARGET_FILE:calibrate> -DCMAKE_DIR=${PROJECT_SOURCE_DIR}/cmake
                 -DSOURCE=${consumer_src}/generate_params -DBINARY=${consumer_bin}/generate_params
                 -DCURVES=${consumer_src}/my_soils.csv -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${consumer_src}/generate_params/run.cmake)
set_tests_properties(consumer.generate_params PROPERTIES LABELS consumer)

# A C-only firmware project (project(fw C)) on the C interface with its own C table:
# through the source tree (whose build type it must not get) and the installed package.
add_test(NAME consumer.c_add_subdirectory
         COMMAND ${CMAKE_COMMAND} -DMODE=add_subdirectory -DSOURCE=${consumer_src}/c -DBINARY=${consumer_bin}/c_add_subdirectory
                 -DCURVES=${consumer_src}/my_soils.csv -DCALIBRATE=$<TARGET_FILE:calibrate>
                 -DGENERATOR=${CMAKE_GENERATOR} -DTRACTION_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DDISABLE=${no_fit_list}
                 -P ${consumer_src}/c/run.cmake)
set_tests_properties(consumer.c_add_subdirectory PROPERTIES LABELS consumer)
add_test(NAME consumer.c_find_package
         COMMAND ${CMAKE_COMMAND} -DMODE=find_package -DSOURCE=${consumer_src}/c -DBINARY=${consumer_bin}/c_find_package
                 -DCURVES=${consumer_src}/my_soils.csv -DCALIBRATE=$<TARGET_FILE:calibrate>
                 -DGENERATOR=${CMAKE_GENERATOR} -DPREFIX=${consumer_bin}/prefix -DDISABLE=${no_fit_list}
                 -P ${consumer_src}/c/run.cmake)
set_tests_properties(consumer.c_find_package PROPERTIES FIXTURES_REQUIRED traction_installed LABELS consumer)
