# libfieldsense_runner and the `fieldsense` executable. The runner couples
# the core to the emulated UR5, the IR camera and the ground-truth process;
# it depends on core, never the other way round.

add_library(fieldsense_runner STATIC
  src/app/compare_command.cpp
  src/app/inspect_command.cpp
  src/app/log.cpp
  src/app/robot_command.cpp
  src/app/run_command.cpp
  src/app/simulate_command.cpp
  src/camera/emulated_ir_camera.cpp
  src/cli.cpp
  src/experiment/belief_file.cpp
  src/experiment/run_loop.cpp
  src/experiment/run_outputs.cpp
  src/experiment/config_reader.cpp
  src/experiment/experiment.cpp
  src/experiment/run_statistics.cpp
  src/experiment/run_report.cpp
  src/experiment/run_checkpoint.cpp
  src/experiment/run_directory.cpp
  src/experiment/scenario_part.cpp
  src/experiment/scenario_config.cpp
  src/experiment/stop_request.cpp
  src/io/file_lock.cpp
  src/io/vtk_writer.cpp
  src/process/ground_truth_table.cpp
  src/process/ground_truth_cache.cpp
  src/process/voxel_simulator.cpp
  src/process/progress.cpp
  src/process/vtk_import.cpp
  src/robot/emulated_ur.cpp
  src/robot/ur_kinematics.cpp)
add_library(fieldsense::runner ALIAS fieldsense_runner)
# Position-independent: the Python module links it into a shared object.
set_target_properties(fieldsense_runner PROPERTIES POSITION_INDEPENDENT_CODE ON)
fieldsense_target_flags(fieldsense_runner)
target_include_directories(fieldsense_runner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(fieldsense_runner PUBLIC fieldsense::core yaml-cpp
  PRIVATE CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::nvecopenmp_shared
    SUNDIALS::sunlinsolspgmr_shared HDF5::HDF5 pugixml::pugixml ZLIB::ZLIB)

add_executable(fieldsense app/main.cpp)
fieldsense_target_flags(fieldsense)
target_link_libraries(fieldsense PRIVATE fieldsense_runner)
install(TARGETS fieldsense RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
