# Installs the built tree to PREFIX, builds examples/minimal_runner against
# the installed package only (find_package(fieldsense CONFIG)), and runs it.
file(REMOVE_RECURSE "${PREFIX}" "${BUILD_DIR}/_minimal_runner_build")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${PREFIX}"
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S "${SOURCE_DIR}/examples/minimal_runner"
  -B "${BUILD_DIR}/_minimal_runner_build" -DCMAKE_PREFIX_PATH=${PREFIX} -DCMAKE_BUILD_TYPE=Release
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring examples/minimal_runner against ${PREFIX} failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build "${BUILD_DIR}/_minimal_runner_build" -j2
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building examples/minimal_runner failed (${rc})")
endif()
execute_process(COMMAND "${BUILD_DIR}/_minimal_runner_build/minimal_runner"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out)
message(STATUS "${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "minimal_runner failed (${rc})")
endif()

# The Python package installed beside it: imported from the prefix alone.
if(PYTHON AND PYTHON_SITE)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PREFIX}/${PYTHON_SITE}"
    "${PYTHON}" -c "import fieldsense, pathlib; p = pathlib.Path(fieldsense._core.__file__).resolve(); assert str(p).startswith(str(pathlib.Path('${PREFIX}').resolve())), p; print('fieldsense', fieldsense.__version__, 'from', p)"
    WORKING_DIRECTORY "${PREFIX}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${out}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "importing the installed Python package from ${PREFIX}/${PYTHON_SITE} failed (${rc}): ${err}")
  endif()
endif()
