# python.install: `cmake --install BUILD_DIR --prefix SCRATCH/prefix`, then
# `python3 -c "import traction; print(traction.__version__)"` with only the installed
# package on the path (run from a directory that holds no package), which must print VERSION.
file(REMOVE_RECURSE ${SCRATCH})
file(MAKE_DIRECTORY ${SCRATCH})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${SCRATCH}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${err}")
endif()
set(site ${SCRATCH}/prefix/${SITE})
if(NOT EXISTS ${site}/traction/__init__.py OR NOT EXISTS ${site}/traction/__init__.pyi)
  message(FATAL_ERROR "the package is not in ${site}/traction")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH PYTHONPATH=${site}
                        ${PYTHON} -c "import traction; print(traction.__version__); print(traction.__file__)"
                WORKING_DIRECTORY ${SCRATCH} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "import traction from ${site} failed: ${err}")
endif()
string(REPLACE "\n" ";" lines "${out}")
list(GET lines 0 version)
list(GET lines 1 where)
if(NOT version STREQUAL VERSION OR NOT where MATCHES "^${site}/traction/")
  message(FATAL_ERROR "installed traction says '${version}' from ${where}, expected ${VERSION} from ${site}")
endif()
file(REMOVE_RECURSE ${SCRATCH})
message(STATUS "traction ${version} imported from ${where}")
