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
# The shared data the project is given (the bunny): beside the checkout.
set(FIELDSENSE_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "Folder holding data/bunny.obj")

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
    set(CMAKE_C_COMPILER_LAUNCHER "${FIELDSENSE_CCACHE}")
    set(CMAKE_CXX_COMPILER_LAUNCHER "${FIELDSENSE_CCACHE}")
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

if(FIELDSENSE_BUILD_RUNNER)
  find_package(CLI11 REQUIRED CONFIG)
  find_package(yaml-cpp REQUIRED CONFIG)
  find_package(nlohmann_json 3.10 REQUIRED CONFIG)
endif()

add_subdirectory(core)
if(FIELDSENSE_BUILD_RUNNER)
  add_subdirectory(runner)
endif()
if(FIELDSENSE_BUILD_BENCH)  # before tests: the filter acceptance test uses bench/acceptance
  add_subdirectory(bench)
endif()
if(FIELDSENSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
