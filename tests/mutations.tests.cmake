# The mutation list of scripts/mutate (tests/mutations.txt) stays true to the sources:
# every original text still in its file, once, and every test it names defined. The
# mutation run itself is long and is not a test (docs/maintaining.md).
find_program(TRACTION_PYTHON3 python3)
if(TRACTION_PYTHON3)
  add_test(NAME mutation_list_matches_the_sources
           COMMAND ${TRACTION_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/mutate --check)
  set_tests_properties(mutation_list_matches_the_sources PROPERTIES LABELS docs)
endif()
