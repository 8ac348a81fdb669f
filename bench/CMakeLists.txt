# Google Benchmark suites, one per concept (<concept>_bench.cpp), sizes as
# benchmark parameters, JSON output. bench/run builds in Release and runs them.
find_package(benchmark REQUIRED CONFIG)

function(fieldsense_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  fieldsense_target_flags(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} fieldsense_build_paths benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # support/
endfunction()

fieldsense_add_bench(geometry_bench SOURCES geometry_bench.cpp LIBS fieldsense::core)
fieldsense_add_bench(model_bench SOURCES model_bench.cpp LIBS fieldsense::core)
fieldsense_add_bench(filter_bench SOURCES filter_bench.cpp LIBS fieldsense::core BLAS::BLAS)

fieldsense_add_bench(cholmod_blas_bench
  SOURCES cholmod_blas_bench.cpp
  LIBS fieldsense::core SuiteSparse::CHOLMOD)
target_include_directories(cholmod_blas_bench SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})

# The filter's acceptance replay (sparse vs dense filter on the AM model), a
# library shared by bench/filter_acceptance and the acceptance test.
add_library(fieldsense_am_replay STATIC acceptance/am_replay.cpp)
fieldsense_target_flags(fieldsense_am_replay)
target_include_directories(fieldsense_am_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fieldsense_am_replay PUBLIC fieldsense::core)
add_executable(filter_acceptance filter_acceptance.cpp)
fieldsense_target_flags(filter_acceptance)
target_link_libraries(filter_acceptance PRIVATE fieldsense_am_replay)
# Whether the information can be propagated less often than the mean: a
# dense study of lumped multi-step predictions (docs/filter.md).
add_executable(lumped_study lumped_study.cpp)
fieldsense_target_flags(lumped_study)
target_link_libraries(lumped_study PRIVATE Eigen3::Eigen)
# Whether the belief can be held as a stationary prior minus a low-rank
# deficit on the AM model: a dense study on the AM replay (docs/filter.md).
add_executable(deficit_study deficit_study.cpp)
fieldsense_target_flags(deficit_study)
target_link_libraries(deficit_study PRIVATE fieldsense_am_replay)
fieldsense_add_bench(planning_bench SOURCES planning_bench.cpp LIBS fieldsense::core)

# Runner-side suites: the ground-truth process, camera rendering, the
# end-to-end loop.
if(FIELDSENSE_BUILD_RUNNER)
  fieldsense_add_bench(process_bench SOURCES process_bench.cpp LIBS fieldsense::runner)
  fieldsense_add_bench(camera_bench SOURCES camera_bench.cpp LIBS fieldsense::runner)
  fieldsense_add_bench(loop_bench SOURCES loop_bench.cpp LIBS fieldsense::runner)
endif()

# The machine's ceilings (compute- and memory-bound, 1 and 2 threads).
fieldsense_add_bench(machine_bench SOURCES machine_bench.cpp LIBS OpenMP::OpenMP_CXX)
