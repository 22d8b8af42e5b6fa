# Consumer builds: the exported package (install + find_package) and add_subdirectory.
set(consumer_src ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
set(consumer_bin ${CMAKE_CURRENT_BINARY_DIR}/consumer)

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

add_test(NAME consumer.add_subdirectory
         COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer_src} ${consumer_bin}/add_subdirectory
                 --build-generator ${CMAKE_GENERATOR}
                 --build-options -DTRACTION_CONSUMER_MODE=add_subdirectory
                                 -DTRACTION_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 --test-command ${consumer_bin}/add_subdirectory/consumer_runtime)
set_tests_properties(consumer.add_subdirectory PROPERTIES LABELS consumer)
