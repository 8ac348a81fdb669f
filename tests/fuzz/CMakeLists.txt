# libFuzzer targets for the readers of outside input (clang only: the
# `fuzz` preset). Only the sources each reader needs are compiled, with
# coverage instrumentation and ASan + UBSan; every target is then a ctest
# test that replays its committed seed corpus and tries a bounded number of
# mutated inputs (about 45 s each here) with a fixed random seed: a finding
# fails the test and leaves its input in the build directory's fuzz/ folder.
# FIELDSENSE_FUZZ_SCALE multiplies the inputs tried; FIELDSENSE_FUZZ_SEED 0
# draws a new seed each run (exploration rather than a repeatable check).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FIELDSENSE_FUZZ needs clang (libFuzzer): configure with the `fuzz` preset")
endif()
set(FIELDSENSE_FUZZ_SCALE 1 CACHE STRING "Multiplies the number of inputs each fuzz test tries")
set(FIELDSENSE_FUZZ_SEED 1 CACHE STRING "libFuzzer's random seed in the fuzz tests (0: a new one each run)")
# Inputs per target for about 45 s on one core of the reference machine.
set(_fs_fuzz_runs_mesh 120000)
set(_fs_fuzz_runs_scan_path 110000)
set(_fs_fuzz_runs_vtk 45000)
set(_fs_fuzz_runs_config 22000)

set(_fs_fuzz_san -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
set(_src ${PROJECT_SOURCE_DIR})
# The readers and what their checks call (the option structs' validate(),
# the policies' names).
file(GLOB _fs_fuzz_policy_sources CONFIGURE_DEPENDS ${_src}/core/src/planning/policies/*.cpp)
add_library(fieldsense_fuzz_readers STATIC
  ${_src}/core/src/options.cpp
  ${_src}/core/src/filter/cholmod_cholesky.cpp
  ${_src}/core/src/filter/belief.cpp
  ${_src}/core/src/filter/dense_kalman_filter.cpp
  ${_src}/core/src/filter/block_tridiagonal_lu.cpp
  ${_src}/core/src/filter/ensemble_kalman_filter.cpp
  ${_src}/core/src/filter/statistics.cpp
  ${_src}/core/src/filter/chordal_completion.cpp
  ${_src}/core/src/filter/congruence.cpp
  ${_src}/core/src/filter/information_filter.cpp
  ${_src}/core/src/filter/ring_pattern.cpp
  ${_src}/core/src/filter/noise_adaptation.cpp
  ${_src}/core/src/geometry/am_part.cpp
  ${_src}/core/src/geometry/inside.cpp
  ${_src}/core/src/geometry/mesh.cpp
  ${_src}/core/src/geometry/mesh_io.cpp
  ${_src}/core/src/geometry/mesh_read_ply.cpp
  ${_src}/core/src/geometry/mesh_read_stl.cpp
  ${_src}/core/src/geometry/point_index.cpp
  ${_src}/core/src/geometry/tool_path.cpp
  ${_src}/core/src/geometry/spot_path.cpp
  ${_src}/core/src/model/deposition_heat_model.cpp
  ${_src}/core/src/model/process_model.cpp
  ${_src}/core/src/model/thermal_network.cpp
  ${_src}/core/src/planning/planner.cpp
  ${_fs_fuzz_policy_sources}
  ${_src}/core/src/planning/policy.cpp
  ${_src}/core/src/sensing/camera.cpp
  ${_src}/core/src/sensing/visibility.cpp
  ${_src}/runner/src/camera/emulated_ir_camera.cpp
  ${_src}/runner/src/experiment/config_reader.cpp
  ${_src}/runner/src/experiment/scenario_config.cpp
  ${_src}/runner/src/process/ground_truth_table.cpp
  ${_src}/runner/src/process/voxel_simulator.cpp
  ${_src}/runner/src/process/vtk_import.cpp)
target_compile_features(fieldsense_fuzz_readers PUBLIC cxx_std_20)
target_compile_options(fieldsense_fuzz_readers PRIVATE -fsanitize=fuzzer-no-link ${_fs_fuzz_san})
target_include_directories(fieldsense_fuzz_readers
  PUBLIC ${_src}/core/include ${_src}/runner/include
  PRIVATE ${_src}/core/src ${_src}/runner/src)
target_include_directories(fieldsense_fuzz_readers SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(fieldsense_fuzz_readers
  PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX yaml-cpp SuiteSparse::CHOLMOD LAPACK::LAPACK BLAS::BLAS
    SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::nvecopenmp_shared SUNDIALS::sunmatrixsparse_shared SUNDIALS::sunlinsolklu_shared
    SUNDIALS::sunlinsolspgmr_shared nanoflann::nanoflann embree tinyobjloader::tinyobjloader_double HDF5::HDF5
    pugixml::pugixml ZLIB::ZLIB spdlog::spdlog nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

foreach(name mesh scan_path config vtk)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${_fs_fuzz_san})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${_fs_fuzz_san})
  target_link_libraries(fuzz_${name} PRIVATE fieldsense_fuzz_readers)
  # The working corpus starts empty in the build tree; the committed seeds stay as they are.
  math(EXPR _runs "${_fs_fuzz_runs_${name}} * ${FIELDSENSE_FUZZ_SCALE}")
  add_test(NAME fuzz_${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1
            UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 OMP_NUM_THREADS=1
            bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:fuzz_${name}>
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_BINARY_DIR}/${name} ${_runs} ${FIELDSENSE_FUZZ_SEED})
  set_tests_properties(fuzz_${name} PROPERTIES TIMEOUT 900 LABELS fuzz)
endforeach()
