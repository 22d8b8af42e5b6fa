# calibrate links the static archives of Ceres's dependencies (cmake/tractionStaticLink.cmake),
# so that its start-up does not load them: none of them may be a shared library it needs.
get_property(static_archives GLOBAL PROPERTY TRACTION_STATIC_ARCHIVES)
if(TRACTION_STATIC_TOOL AND static_archives)
  list(JOIN static_archives "," archive_list)  # add_test would split a ';' list
  add_test(NAME calibrate_loads_no_archived_library
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DOBJDUMP=${CMAKE_OBJDUMP}
                   -DARCHIVES=${archive_list} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_static_link.cmake)
  set_tests_properties(calibrate_loads_no_archived_library PROPERTIES LABELS cli)
endif()
