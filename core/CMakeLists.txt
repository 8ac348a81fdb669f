# libfieldsense_core — the estimator. Depends on Eigen, CHOLMOD, SUNDIALS and
# OpenMP; never on anything in runner/ (DESIGN.md dependency rule).

set(_fs_git_cpp "${CMAKE_CURRENT_BINARY_DIR}/generated/git_commit.cpp")
add_custom_target(fieldsense_git_info
  COMMAND "${CMAKE_COMMAND}" -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${_fs_git_cpp}
          -P "${PROJECT_SOURCE_DIR}/cmake/GitInfo.cmake"
  BYPRODUCTS "${_fs_git_cpp}"
  COMMENT "Recording the git commit")

if(FIELDSENSE_SHARED_CORE)
  set(_fs_core_type SHARED)
else()
  set(_fs_core_type STATIC)
endif()

# A policy is one source file in src/planning/policies/ (and one line of
# policy_list.h): compiled without being listed here.
file(GLOB _fs_policy_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/planning/policies/*.cpp)
add_library(fieldsense_core ${_fs_core_type}
  src/blas.cpp
  src/estimator.cpp
  src/version.cpp
  src/options.cpp
  src/filter/cholmod_cholesky.cpp
  src/filter/belief.cpp
  src/filter/dense_kalman_filter.cpp
  src/filter/block_tridiagonal_lu.cpp
  src/filter/ensemble_kalman_filter.cpp
  src/filter/low_rank_filter.cpp
  src/filter/statistics.cpp
  src/filter/chordal_completion.cpp
  src/filter/congruence.cpp
  src/filter/information_filter.cpp
  src/filter/ring_pattern.cpp
  src/filter/innovation.cpp
  src/filter/noise_adaptation.cpp
  src/filter/parameter_filter.cpp
  src/geometry/am_part.cpp
  src/geometry/control_points.cpp
  src/geometry/inside.cpp
  src/geometry/mesh.cpp
  src/geometry/mesh_part.cpp
  src/geometry/mesh_io.cpp
  src/geometry/mesh_read_ply.cpp
  src/geometry/mesh_read_stl.cpp
  src/geometry/neighbour_graph.cpp
  src/geometry/point_index.cpp
  src/geometry/subdivision.cpp
  src/geometry/tool_path.cpp
  src/geometry/spot_path.cpp
  src/model/deposition_heat_model.cpp
  src/model/process_model.cpp
  src/model/mesh_heat_model.cpp
  src/model/thermal_network.cpp
  src/planning/planner.cpp
  src/planning/policy.cpp
  ${_fs_policy_sources}
  src/sensing/camera.cpp
  src/sensing/visibility.cpp
  "${_fs_git_cpp}")
add_library(fieldsense::core ALIAS fieldsense_core)
add_dependencies(fieldsense_core fieldsense_git_info)
set_target_properties(fieldsense_core PROPERTIES
  EXPORT_NAME core
  OUTPUT_NAME fieldsense_core
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  POSITION_INDEPENDENT_CODE ON
  # No <target>_EXPORTS define (nothing reads it): the shared and the static
  # core compile alike, so either build is served from the other's ccache.
  DEFINE_SYMBOL "")
fieldsense_target_flags(fieldsense_core)
target_compile_definitions(fieldsense_core PRIVATE FIELDSENSE_VERSION="${PROJECT_VERSION}")
target_include_directories(fieldsense_core
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fieldsense_core
  PUBLIC
    Eigen3::Eigen
    OpenMP::OpenMP_CXX
  PRIVATE
    SuiteSparse::CHOLMOD
    LAPACK::LAPACK
    BLAS::BLAS
    SUNDIALS::cvode_shared
    SUNDIALS::nvecserial_shared
    SUNDIALS::sunmatrixsparse_shared
    SUNDIALS::sunlinsolklu_shared
    nanoflann::nanoflann
    embree
    tinyobjloader::tinyobjloader_double
    ${CMAKE_DL_LIBS})
# sunlinsol_klu.h includes <klu.h>, which Debian puts in /usr/include/suitesparse.
target_include_directories(fieldsense_core SYSTEM PRIVATE ${CHOLMOD_INCLUDE_DIR})

# --- installed package: headers, library, fieldsenseConfig.cmake ----------
include(CMakePackageConfigHelpers)
set(_fs_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/fieldsense")
install(TARGETS fieldsense_core EXPORT fieldsenseTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/fieldsense DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT fieldsenseTargets NAMESPACE fieldsense:: DESTINATION ${_fs_cmake_dir})
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/fieldsenseConfig.cmake.in"
  "${CMAKE_CURRENT_BINARY_DIR}/fieldsenseConfig.cmake"
  INSTALL_DESTINATION ${_fs_cmake_dir})
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/fieldsenseConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/fieldsenseConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/fieldsenseConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/FindCHOLMOD.cmake"
  DESTINATION ${_fs_cmake_dir})
