# GoogleTest suite, mirroring core/ and runner/. Each test names the
# independent reference it compares to.
find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

# fieldsense_add_test(<name> SOURCES ... LIBS ... [LOCK resource] [THREADS n])
# THREADS: OpenMP threads per test process (default 2). ctest runs two
# tests at once on this 2-core machine; a 2-thread team beside another busy
# test stalls at every barrier (SimulateCommand.ResumeEqualsAnUninterruptedRun:
# 9.6 s alone, 31 s beside a busy core with 2 threads, 17 s with 1).
function(fieldsense_add_test name)
  cmake_parse_arguments(ARG "" "LOCK;THREADS" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_THREADS)
    set(ARG_THREADS 2)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  fieldsense_target_flags(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} fieldsense_build_paths GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE FIELDSENSE_EXPECTED_VERSION="${PROJECT_VERSION}")
  # Tests that share a cached ground truth hold a lock on it (one at a time).
  set(lock)
  if(ARG_LOCK)
    set(lock RESOURCE_LOCK ${ARG_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=${ARG_THREADS}" ${lock})
endfunction()

fieldsense_add_test(core_foundation_test
  SOURCES core/blas_test.cpp core/version_test.cpp
  LIBS fieldsense::core)

fieldsense_add_test(core_geometry_test
  SOURCES
    core/geometry/am_part_test.cpp
    core/geometry/control_points_test.cpp
    core/geometry/mesh_io_test.cpp
    core/geometry/mesh_part_test.cpp
    core/geometry/neighbour_graph_test.cpp
    core/geometry/point_index_test.cpp
    core/geometry/subdivision_test.cpp
  LIBS fieldsense::core)

fieldsense_add_test(core_filter_test
  SOURCES core/filter/filter_test.cpp core/filter/filter_conformance_test.cpp core/filter/parameter_filter_test.cpp
          core/filter/ensemble_filter_test.cpp core/filter/low_rank_filter_test.cpp
    core/filter/noise_adaptation_test.cpp
  LIBS fieldsense::core SuiteSparse::CHOLMOD)
# White-box tests of core/src details (the CHOLMOD wrapper) and the textbook
# filter of bench/acceptance as an oracle.
target_include_directories(core_filter_test PRIVATE ${PROJECT_SOURCE_DIR}/core/src ${PROJECT_SOURCE_DIR}/bench)

# The filter's acceptance on the AM model (a small part; bench/filter_acceptance
# runs the default one). Needs the bench tree (not in the sanitizer build).
if(TARGET fieldsense_am_replay)
  fieldsense_add_test(core_filter_acceptance_test
    SOURCES core/filter/filter_acceptance_test.cpp
    LIBS fieldsense_am_replay)
endif()

fieldsense_add_test(core_sensing_test
  SOURCES core/sensing/sensing_test.cpp core/planning/planning_test.cpp core/planning/policy_test.cpp
  LIBS fieldsense::core)

fieldsense_add_test(core_model_test
  SOURCES core/model/heat_model_test.cpp core/model/heat_model_conformance_test.cpp core/model/mesh_heat_model_test.cpp
  LIBS fieldsense::core)

if(FIELDSENSE_BUILD_RUNNER)
  fieldsense_add_test(runner_cli_test
    SOURCES runner/app/cli_test.cpp runner/app/inspect_test.cpp runner/app/robot_cli_test.cpp
    LIBS fieldsense::runner nlohmann_json::nlohmann_json)
  target_include_directories(runner_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/runner/src)  # experiment/scenario_part.h
  fieldsense_add_test(runner_experiment_test
    SOURCES runner/experiment/scenario_config_test.cpp runner/experiment/run_statistics_test.cpp runner/io/vtk_writer_test.cpp
    LIBS fieldsense::runner)

  # The simulator's small grids: one thread each (no test here is about threads).
  fieldsense_add_test(runner_process_test
    SOURCES runner/process/voxel_simulator_test.cpp runner/process/ground_truth_test.cpp runner/process/ground_truth_conformance_test.cpp
      runner/process/vtk_import_test.cpp runner/process/progress_test.cpp
    LIBS fieldsense::runner HDF5::HDF5 ZLIB::ZLIB
    THREADS 1)
  target_include_directories(runner_process_test PRIVATE ${PROJECT_SOURCE_DIR}/bench)  # support/linear_table.h

  fieldsense_add_test(runner_robot_test
    SOURCES runner/robot/ur_kinematics_test.cpp runner/robot/robot_driver_conformance_test.cpp runner/camera/camera_test.cpp runner/camera/thermal_camera_conformance_test.cpp
    LIBS fieldsense::runner)

  # configs/small.yaml end to end (simulates its ground truth first, or
  # finds it in the cache it shares with the compare test and the benchmark
  # smoke test; not under the sanitizers, where it would take most of CI's
  # budget — the units it runs are all tested there).
  if(NOT FIELDSENSE_SANITIZE)
    fieldsense_add_test(runner_run_test
      SOURCES runner/experiment/run_test.cpp
      LIBS fieldsense::runner HDF5::HDF5 nlohmann_json::nlohmann_json
      LOCK small_truth_cache)
    target_include_directories(runner_run_test PRIVATE ${PROJECT_SOURCE_DIR}/runner/src  # experiment/run_directory.h
                                                       ${CMAKE_CURRENT_SOURCE_DIR}/runner/app)  # cli_runner.h
  endif()

  # `fieldsense compare` through the executable (child runs); its ground
  # truth shares a cache with the benchmark smoke test, one at a time.
  if(NOT FIELDSENSE_SANITIZE)
    add_executable(runner_compare_test runner/app/compare_test.cpp)
    fieldsense_target_flags(runner_compare_test)
    target_link_libraries(runner_compare_test PRIVATE nlohmann_json::nlohmann_json fieldsense_build_paths GTest::gtest GTest::gtest_main)
    add_dependencies(runner_compare_test fieldsense)
    gtest_discover_tests(runner_compare_test DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" RESOURCE_LOCK small_truth_cache)
  endif()

  # The executable itself, as a user runs it.
  add_test(NAME fieldsense_version COMMAND fieldsense --version)
  set_tests_properties(fieldsense_version PROPERTIES
    PASS_REGULAR_EXPRESSION "BLAS: OpenBLAS.*\\(openmp, 1 thread\\)")
  add_test(NAME fieldsense_unknown_subcommand_exits_2
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fieldsense> -DARGS=no-such-command -DEXPECT=2
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  add_test(NAME fieldsense_unknown_option_exits_2
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:fieldsense> -DARGS=--no-such-option -DEXPECT=2
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.cmake)
  # A user's clone: every shipped config and the README's quick commands
  # from a copy of the tracked files with nothing beside it (not under the
  # sanitizers: bunny_large's 100k control points take minutes there).
  if(NOT FIELDSENSE_SANITIZE)
    add_test(NAME clean_checkout_runs_every_config
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/clean_checkout.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:fieldsense>)
    set_tests_properties(clean_checkout_runs_every_config PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600)
    # A full disk (a file-size limit): exit 1 naming the file, resumable.
    add_test(NAME full_disk_is_an_error_naming_the_file
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk.sh $<TARGET_FILE:fieldsense> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bench_cache)
    set_tests_properties(full_disk_is_an_error_naming_the_file PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600
      RESOURCE_LOCK small_truth_cache)
    # SIGINT/SIGTERM: exit 128 + signal, one line, resumable to the uninterrupted result.
    add_test(NAME stop_signal_leaves_the_run_resumable
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stop_signal.sh $<TARGET_FILE:fieldsense> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/bench_cache)
    set_tests_properties(stop_signal_leaves_the_run_resumable PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600
      RESOURCE_LOCK small_truth_cache)
  endif()
endif()

# Others plug the core into their own runners: install the package into a
# scratch prefix and build examples/minimal_runner against it, then run it;
# with the Python module, import it from the prefix's site-packages.
# (Not under sanitizers: the example is built without them.)
if(NOT FIELDSENSE_SANITIZE)
  add_test(NAME installed_package_minimal_runner
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DPREFIX=${PROJECT_BINARY_DIR}/_install_test
      "-DPYTHON=${FIELDSENSE_PYTHON_EXECUTABLE}" "-DPYTHON_SITE=${FIELDSENSE_PYTHON_INSTALL_DIR}"
      -P ${CMAKE_CURRENT_SOURCE_DIR}/installed_package.cmake)
  set_tests_properties(installed_package_minimal_runner PROPERTIES TIMEOUT 600)
endif()

# The benchmark report's quick mode as a smoke test: every suite
# at its smallest size, once, and the report rendered — so the benchmarks
# and bench/report.py never rot. Not under sanitizers (no bench tree there).
if(FIELDSENSE_BUILD_BENCH AND FIELDSENSE_BUILD_RUNNER AND NOT FIELDSENSE_SANITIZE)
  add_test(NAME bench_quick_report
    COMMAND bash ${PROJECT_SOURCE_DIR}/bench/run --quick --no-build --build-dir ${PROJECT_BINARY_DIR}
            --out ${PROJECT_BINARY_DIR}/bench_quick)
  set_tests_properties(bench_quick_report PROPERTIES
    PASS_REGULAR_EXPRESSION "bench/run: wrote .*REPORT.md"
    FAIL_REGULAR_EXPRESSION "FAILED|Traceback"
    RESOURCE_LOCK small_truth_cache
    TIMEOUT 900)
endif()

# The Python package: the pytest suite against the build tree's module
# (tests/python), and `pip install --no-build-isolation .` into a fresh
# venv with the import that proves it.
if(DEFINED FIELDSENSE_PYTHON_TEST_DIR)
  string(TOUPPER "${CMAKE_BUILD_TYPE}" _fs_bt)
  add_test(NAME python_suite
           COMMAND "${FIELDSENSE_PYTHON_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python")
  set_tests_properties(python_suite PROPERTIES
    ENVIRONMENT "PYTHONPATH=${FIELDSENSE_PYTHON_TEST_DIR};FIELDSENSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};FIELDSENSE_EXECUTABLE=$<TARGET_FILE:fieldsense>;FIELDSENSE_TRUTH_CACHE=${PROJECT_BINARY_DIR}/bench_cache;FIELDSENSE_VERSION=${PROJECT_VERSION};OMP_NUM_THREADS=2")
  add_test(NAME python_pip_install
           COMMAND bash "${PROJECT_SOURCE_DIR}/tests/python/pip_install.sh" "${FIELDSENSE_PYTHON_EXECUTABLE}"
                   "${CMAKE_CURRENT_BINARY_DIR}/pip_install" "${PROJECT_VERSION}")
  # The build's own flags: the pip build's compile is served from its ccache.
  set_tests_properties(python_pip_install PROPERTIES ENVIRONMENT
    "FIELDSENSE_CMAKE_ARGS=-DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} '-DCMAKE_CXX_FLAGS_${_fs_bt}=${CMAKE_CXX_FLAGS_${_fs_bt}}' '-DCMAKE_C_FLAGS_${_fs_bt}=${CMAKE_C_FLAGS_${_fs_bt}}' -DFIELDSENSE_WERROR=${FIELDSENSE_WERROR}")
endif()
