# A project that uses traction the two ways a user would: an installed package found
# with find_package(), or the source tree added with add_subdirectory() (the way a
# firmware build takes the header-only runtime).
cmake_minimum_required(VERSION 3.25)
project(traction_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

if(TRACTION_CONSUMER_MODE STREQUAL "find_package")
  find_package(traction 0.1 REQUIRED)
  add_executable(consumer_fit fit_consumer.cc)
  target_link_libraries(consumer_fit PRIVATE traction::fit traction::runtime)
elseif(TRACTION_CONSUMER_MODE STREQUAL "add_subdirectory")
  set(TRACTION_RUNTIME_ONLY ON CACHE BOOL "" FORCE)
  add_subdirectory(${TRACTION_SOURCE_DIR} traction)
else()
  message(FATAL_ERROR "set TRACTION_CONSUMER_MODE to find_package or add_subdirectory")
endif()
add_executable(consumer_runtime runtime_consumer.cc)
target_link_libraries(consumer_runtime PRIVATE traction::runtime)
