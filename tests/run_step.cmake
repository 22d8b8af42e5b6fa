# run_step(ok|fail COMMAND...): runs one step of a scripted test (cmake -P) and stops the
# test with the command and its output unless it succeeded (ok) or failed (fail). Sets
# `out` (stdout) and `log` (stdout and stderr) in the caller.
function(run_step expect)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE stdout ERROR_VARIABLE stderr)
  list(JOIN ARGN " " cmd)
  if(expect STREQUAL "ok" AND NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n${stdout}\n${stderr}")
  elseif(expect STREQUAL "fail" AND rc EQUAL 0)
    message(FATAL_ERROR "should have failed: ${cmd}\n${stdout}")
  endif()
  set(out "${stdout}" PARENT_SCOPE)
  set(log "${stdout}${stderr}" PARENT_SCOPE)
endfunction()
