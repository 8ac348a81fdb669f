# Google Benchmark suites, one per concept (<concept>_bench.cpp), sizes as
# benchmark parameters, JSON output. bench/run builds in Release and runs them.
find_package(benchmark REQUIRED CONFIG)

function(fieldsense_add_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  fieldsense_target_flags(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE FIELDSENSE_SHARED_DATA_DIR="${FIELDSENSE_SHARED_DIR}/data")
endfunction()

fieldsense_add_bench(geometry_bench SOURCES geometry_bench.cpp LIBS fieldsense::core)
fieldsense_add_bench(model_bench SOURCES model_bench.cpp LIBS fieldsense::core)
fieldsense_add_bench(filter_bench SOURCES filter_bench.cpp LIBS fieldsense::core)

fieldsense_add_bench(cholmod_blas_bench
  SOURCES cholmod_blas_bench.cpp
  LIBS fieldsense::core SuiteSparse::CHOLMOD)
target_include_directories(cholmod_blas_bench SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})
