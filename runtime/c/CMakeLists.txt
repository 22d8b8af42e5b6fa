# traction::c: the C interface (include/traction/c/traction.h) over the header-only C++
# runtime, one static library. It is compiled as C++17 without exceptions, RTTI or
# thread-safe statics and uses nothing of the C++ library that needs linking, so a C
# program (project(fw C), C99) links it with its C driver; the C++ requirements stay
# private, so a C-only project never needs a C++ compiler feature.
add_library(traction_c STATIC traction_c.cc)
add_library(traction::c ALIAS traction_c)
set_target_properties(traction_c PROPERTIES EXPORT_NAME c)
target_compile_features(traction_c PRIVATE cxx_std_17)
target_compile_options(traction_c PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-fno-exceptions -fno-rtti -fno-threadsafe-statics>)
target_link_libraries(traction_c PRIVATE traction_runtime $<BUILD_INTERFACE:traction_warnings>)
target_include_directories(traction_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/../include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The runtime's cosf, sinf, sqrtf, tanf: libm (glibc, newlib).
target_link_libraries(traction_c INTERFACE $<$<PLATFORM_ID:Linux,Generic>:m>)
if(TRACTION_INSTALL)
  install(TARGETS traction_c EXPORT tractionRuntimeTargets)
endif()
# Added to another project: built only when one of its targets links it.
if(NOT PROJECT_IS_TOP_LEVEL)
  set_target_properties(traction_c PROPERTIES EXCLUDE_FROM_ALL ON)
endif()
