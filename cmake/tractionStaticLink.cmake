# traction_static_link_alternative(TARGET ARCHIVES name... SHARED name...)
#
# Gives the imported TARGET a second set of link dependencies, used by the targets whose
# property TRACTION_STATIC_LINK is true: the static archives lib<name>.a of ARCHIVES
# (searched beside the shared libraries, then in the compiler's own directories) and the
# shared libraries of SHARED (names or file names), for which no usable archive exists. Every other consumer
# (the libraries, the tests, the Python module) links TARGET as its package says.
#
# Why: Debian's static Ceres names the shared SuiteSparse, LAPACK/BLAS/ATLAS, glog and
# gflags, which pull gfortran, quadmath and OpenMP; the dynamic linker must load and
# relocate all of them at every start of a process although the dense solves never call
# them. Linked from the archives, only the objects the executable references are copied
# and their relocations are resolved at link time.
#
# When an archive is missing, TARGET keeps its one set of dependencies, a STATUS
# message says which archive was missing and calibrate_loads_no_archived_library fails.
function(traction_static_link_alternative target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "ARCHIVES;SHARED")
  # What the tools should not load, for tests/static_link.tests.cmake (also when it falls back).
  set_property(GLOBAL APPEND PROPERTY TRACTION_STATIC_ARCHIVES ${arg_ARCHIVES})
  set(static_list "")
  foreach(name IN LISTS arg_ARCHIVES)
    find_library(TRACTION_STATIC_${name} NAMES lib${name}.a NO_CACHE)
    if(NOT TRACTION_STATIC_${name})
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=lib${name}.a
                      OUTPUT_VARIABLE from_compiler OUTPUT_STRIP_TRAILING_WHITESPACE)
      if(IS_ABSOLUTE "${from_compiler}" AND EXISTS "${from_compiler}")
        set(TRACTION_STATIC_${name} "${from_compiler}")
      endif()
    endif()
    if(NOT TRACTION_STATIC_${name})
      message(STATUS "${target}: no lib${name}.a, so the tools link its shared libraries")
      return()
    endif()
    list(APPEND static_list "${TRACTION_STATIC_${name}}")
  endforeach()
  foreach(name IN LISTS arg_SHARED)
    find_library(TRACTION_SHARED_${name} NAMES ${name} NO_CACHE)
    if(NOT TRACTION_SHARED_${name})
      message(STATUS "${target}: no shared library ${name}, so the tools link its shared libraries")
      return()
    endif()
    list(APPEND static_list "${TRACTION_SHARED_${name}}")
  endforeach()
  list(APPEND static_list Threads::Threads m ${CMAKE_DL_LIBS})
  get_target_property(shared_list ${target} INTERFACE_LINK_LIBRARIES)
  # Link items only: the consumers that set TRACTION_STATIC_LINK are executables that
  # include none of the package's headers.
  set(static_items "")
  foreach(item IN LISTS static_list)
    list(APPEND static_items "$<LINK_ONLY:${item}>")
  endforeach()
  list(JOIN static_items "$<SEMICOLON>" static_joined)
  list(JOIN shared_list "$<SEMICOLON>" shared_joined)
  set_property(TARGET ${target} PROPERTY INTERFACE_LINK_LIBRARIES
               "$<IF:$<BOOL:$<TARGET_PROPERTY:TRACTION_STATIC_LINK>>,${static_joined},${shared_joined}>")
  message(STATUS "${target}: tools with TRACTION_STATIC_LINK link the static archives of its dependencies")
endfunction()
