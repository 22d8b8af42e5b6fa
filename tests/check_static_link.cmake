# Fails when EXE needs a shared library lib<name>.so of one of the ARCHIVES (comma
# separated) that cmake/tractionStaticLink.cmake links statically; OBJDUMP -p lists
# what the dynamic linker loads.
execute_process(COMMAND "${OBJDUMP}" -p "${EXE}" OUTPUT_VARIABLE headers RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${OBJDUMP} -p ${EXE} failed (${rc})")
endif()
string(REPLACE "," "|" names "${ARCHIVES}")
string(REGEX MATCHALL "NEEDED +[^\n]+" needed "${headers}")
set(loaded "")
foreach(line IN LISTS needed)
  if(line MATCHES "NEEDED +lib(${names})\\.so")
    list(APPEND loaded "${line}")
  endif()
endforeach()
if(loaded)
  list(JOIN loaded "\n  " text)
  message(FATAL_ERROR "${EXE} loads at its start what it should link statically:\n  ${text}\n"
                      "(a STATUS line of the configure run names the missing archive)")
endif()
