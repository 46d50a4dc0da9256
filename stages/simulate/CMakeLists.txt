add_library(endoproto_simulate STATIC
  chain_model.cpp
  chain_data.cpp
  dynamics.cpp
  sma_actuator.cpp
  contact.cpp
  moving_wall.cpp
  model_from_design.cpp
  simulator.cpp
  step_response.cpp
  duct_run.cpp
  follow.cpp
  trajectory_geometry.cpp
  agents.cpp
  self_collision.cpp)
target_include_directories(endoproto_simulate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_simulate PUBLIC endoproto_formats Eigen3::Eigen PRIVATE fcl)
endoproto_solver_lto_objects(endoproto_simulate)

# The live session: a duct run driven by commands as they arrive (endoproto-navigate's core) and
# its replay from a recorded log (endoproto-simulate --replay).
add_library(endoproto_live_session STATIC live_command.cpp live_session.cpp session_replay.cpp)
target_link_libraries(endoproto_live_session PUBLIC endoproto_simulate endoproto_formats Eigen3::Eigen)

# The PNG snapshots (--frames) are the program's, so the library stays free of OpenCV. They are
# drawn with OpenCV and encoded by formats/png_encode: OpenCV's codec library would load over a
# hundred shared libraries (through GDAL) at every start, 0.13 s of a short run.
add_executable(endoproto-simulate main.cpp snapshots.cpp duct_series.cpp)
target_link_libraries(endoproto-simulate PRIVATE endoproto_large_pages endoproto_simulate endoproto_live_session endoproto_moving_duct endoproto_cli nlohmann_json::nlohmann_json
                      opencv_core opencv_imgproc)
endoproto_solver_lto_program(endoproto-simulate)

# The CLI test runs the executable: build it first. Deferred to the end of the configuration,
# when the test targets exist.
function(endoproto_simulate_cli_test_dependency)
  if(TARGET test_simulate_cli)
    add_dependencies(test_simulate_cli endoproto-simulate)
  endif()
  # The control figures make their ducts with the earlier stages' programs (skipped when a stage
  # is not configured).
  if(TARGET test_control)
    foreach(program endoproto-phantom endoproto-devoxelise endoproto-centreline)
      if(TARGET ${program})
        add_dependencies(test_control ${program})
      endif()
    endforeach()
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_simulate_cli_test_dependency)

# For scripts/bench-simulate: our step rate, and the MuJoCo peer when libmujoco-dev is installed.
if(ENDOPROTO_BUILD_BENCHMARKS)
  add_executable(endoproto-bench-simulate bench/bench_simulate.cpp)
  target_link_libraries(endoproto-bench-simulate PRIVATE endoproto_large_pages endoproto_simulate CLI11::CLI11
                        nlohmann_json::nlohmann_json)
  endoproto_solver_lto_program(endoproto-bench-simulate)
  find_package(mujoco QUIET)
  if(mujoco_FOUND)
    add_executable(endoproto-bench-simulate-mujoco bench/bench_simulate_mujoco.cpp)
    target_link_libraries(endoproto-bench-simulate-mujoco PRIVATE endoproto_large_pages endoproto_simulate mujoco::mujoco
                          CLI11::CLI11 nlohmann_json::nlohmann_json)
  endif()
endif()
