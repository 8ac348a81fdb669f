# Runs EXE with ARGS (a ;-list) and fails unless the exit code is EXPECT.
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "exit code ${rc}; stderr: ${err}")
if(NOT rc EQUAL EXPECT)
  message(FATAL_ERROR "expected exit code ${EXPECT}, got ${rc}")
endif()
if(err STREQUAL "")
  message(FATAL_ERROR "expected an error message on stderr")
endif()
