# The Python package `fieldsense`: the compiled module fieldsense._core
# (pybind11) over the core and the runner, and the pure-Python files
# beside it. In the build tree the package is build/<preset>/python/fieldsense
# (PYTHONPATH=build/<preset>/python); `cmake --install` puts it in the
# prefix's site-packages (FIELDSENSE_PYTHON_INSTALL_DIR); `pip install .`
# builds it through setup.py.

string(TOUPPER "${FIELDSENSE_PYTHON}" _fs_python)
if(_fs_python STREQUAL "OFF" OR (FIELDSENSE_SANITIZE AND NOT _fs_python STREQUAL "ON"))
  return()  # under the sanitizers the interpreter would have to preload their runtime
endif()
# Debian's interpreter, where scripts/setup.sh installs numpy and pytest,
# unless one is named (pip names its own).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
if(_fs_python STREQUAL "ON")
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 REQUIRED CONFIG)
else()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(NOT Python3_FOUND OR NOT pybind11_FOUND)
    message(STATUS "fieldsense: no Python module (Python 3 headers or pybind11 not found; scripts/setup.sh installs them)")
    return()
  endif()
endif()

set(FIELDSENSE_PYTHON_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/fieldsense" CACHE PATH
    "Where the build puts the package (pip's build sets its own)")
pybind11_add_module(fieldsense_python MODULE NO_EXTRAS
  src/module.cpp
  src/common.cpp
  src/geometry.cpp
  src/model.cpp
  src/filter.cpp
  src/sensing.cpp
  src/planning.cpp
  src/runner.cpp)
fieldsense_target_flags(fieldsense_python)
set_target_properties(fieldsense_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY "${FIELDSENSE_PYTHON_OUTPUT_DIR}")
target_include_directories(fieldsense_python PRIVATE "${PROJECT_SOURCE_DIR}/runner/src")
target_link_libraries(fieldsense_python PRIVATE fieldsense::runner CLI11::CLI11)

set(_fs_py_files __init__.py)
foreach(f IN LISTS _fs_py_files)
  configure_file(fieldsense/${f} "${FIELDSENSE_PYTHON_OUTPUT_DIR}/${f}" COPYONLY)
endforeach()

execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import os, sysconfig; print(os.path.normpath(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '.', 'base': '.'})))"
  OUTPUT_VARIABLE _fs_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(FIELDSENSE_PYTHON_INSTALL_DIR "${_fs_site}" CACHE STRING "site-packages under the install prefix")
# The installed module finds the installed core relative to itself, under any prefix.
file(RELATIVE_PATH _fs_to_lib "/prefix/${FIELDSENSE_PYTHON_INSTALL_DIR}/fieldsense" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(fieldsense_python PROPERTIES INSTALL_RPATH "$ORIGIN/${_fs_to_lib}")
install(TARGETS fieldsense_python LIBRARY DESTINATION "${FIELDSENSE_PYTHON_INSTALL_DIR}/fieldsense")
foreach(f IN LISTS _fs_py_files)
  install(FILES fieldsense/${f} DESTINATION "${FIELDSENSE_PYTHON_INSTALL_DIR}/fieldsense")
endforeach()

# The tests: the pytest suite against the build tree's package, and the
# pip install into a fresh venv (tests/python).
if(FIELDSENSE_BUILD_TESTS)
  set(FIELDSENSE_PYTHON_TEST_DIR "${CMAKE_CURRENT_BINARY_DIR}" PARENT_SCOPE)
  set(FIELDSENSE_PYTHON_EXECUTABLE "${Python3_EXECUTABLE}" PARENT_SCOPE)
endif()
