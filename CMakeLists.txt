cmake_minimum_required(VERSION 3.25)
project(fieldsense VERSION 0.1.0
  DESCRIPTION "Active perception of temperature fields: sparse information filter core and runner"
  LANGUAGES C CXX)

option(FIELDSENSE_BUILD_RUNNER "Build the runner library and the fieldsense executable" ON)
option(FIELDSENSE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FIELDSENSE_BUILD_BENCH "Build the Google Benchmark suites" ON)
option(FIELDSENSE_WERROR "Treat warnings in project code as errors" OFF)
option(FIELDSENSE_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(FIELDSENSE_SHARED_CORE "Build libfieldsense_core as a shared library" ON)
option(FIELDSENSE_USE_CCACHE "Use ccache when it is installed" ON)
# The Python module (fieldsense._core, pybind11): on where Python 3 with its
# headers and pybind11 are found (scripts/setup.sh installs them); ON
# makes them required.
set(FIELDSENSE_PYTHON "AUTO" CACHE STRING "Build the Python module: AUTO, ON or OFF")
option(FIELDSENSE_FUZZ "Build only the libFuzzer targets of the input readers (clang; the fuzz preset)" OFF)
# The data the tests and benchmarks read (the bunny mesh): data/ in the repository.
set(FIELDSENSE_DATA_DIR "${PROJECT_SOURCE_DIR}/data")

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(FIELDSENSE_USE_CCACHE)
  find_program(FIELDSENSE_CCACHE ccache)
  if(FIELDSENSE_CCACHE)
    # Paths under the source tree hashed relative to it, the build
    # directory not hashed: another checkout of the same commit (CI's
    # fresh clone) is served from the cache.
    set(_fs_ccache env "CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}" CCACHE_NOHASHDIR=1 "${FIELDSENSE_CCACHE}")
    set(CMAKE_C_COMPILER_LAUNCHER ${_fs_ccache})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${_fs_ccache})
  endif()
endif()

include(GNUInstallDirs)
include(FieldsenseCompilerFlags)
set(CMAKE_INSTALL_RPATH "${CMAKE_INSTALL_FULL_LIBDIR}")

# Dependencies, all through imported targets.
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(CHOLMOD REQUIRED)
find_package(BLAS REQUIRED)
find_package(LAPACK REQUIRED)
find_package(SUNDIALS 6.4 REQUIRED CONFIG)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nanoflann REQUIRED CONFIG)
find_package(embree 3 REQUIRED CONFIG)
find_package(tinyobjloader REQUIRED CONFIG)

if(FIELDSENSE_BUILD_RUNNER OR FIELDSENSE_FUZZ)
  find_package(CLI11 REQUIRED CONFIG)
  find_package(spdlog REQUIRED CONFIG)
  find_package(yaml-cpp REQUIRED CONFIG)
  find_package(nlohmann_json 3.10 REQUIRED CONFIG)
  find_package(HDF5 REQUIRED COMPONENTS C)
  find_package(pugixml REQUIRED CONFIG)
  find_package(ZLIB REQUIRED)
endif()

if(FIELDSENSE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(core)
if(FIELDSENSE_BUILD_RUNNER)
  add_subdirectory(runner)
  add_subdirectory(python)
endif()
# The paths the tests and benchmarks use, in one generated file
# (tests/support/build_paths.h).
if(FIELDSENSE_BUILD_TESTS OR FIELDSENSE_BUILD_BENCH)
  set(FS_SOURCE_DIR "${PROJECT_SOURCE_DIR}")
  set(FS_DATA_DIR "${FIELDSENSE_DATA_DIR}")
  set(FS_TRUTH_CACHE "${PROJECT_BINARY_DIR}/bench_cache")
  if(FIELDSENSE_BUILD_RUNNER)
    set(FS_EXECUTABLE "$<TARGET_FILE:fieldsense>")
  else()
    set(FS_EXECUTABLE "")
  endif()
  configure_file(tests/support/build_paths.cpp.in "${PROJECT_BINARY_DIR}/generated/build_paths.cpp.gen" @ONLY)
  file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/generated/build_paths.cpp"
       INPUT "${PROJECT_BINARY_DIR}/generated/build_paths.cpp.gen")
  add_library(fieldsense_build_paths STATIC "${PROJECT_BINARY_DIR}/generated/build_paths.cpp")
  target_include_directories(fieldsense_build_paths PUBLIC "${PROJECT_SOURCE_DIR}/tests/support")
  target_compile_features(fieldsense_build_paths PUBLIC cxx_std_20)
endif()
if(FIELDSENSE_BUILD_BENCH)  # before tests: the filter acceptance test uses bench/acceptance
  add_subdirectory(bench)
endif()
if(FIELDSENSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
