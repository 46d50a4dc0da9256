# endoproto_optimise: the genetic algorithm engine and the level-1 (geometric) objective, and the
# thin endoproto-optimise. PCL (kd-tree) stays inside polyline_distance.cpp.
add_library(endoproto_optimise STATIC
  genome.cpp
  genetic_algorithm.cpp
  worker_pool.cpp
  trajectory.cpp
  polyline_distance.cpp
  trajectory_follower.cpp
  level1_objective.cpp
  phantom_trajectories.cpp
  population_file.cpp
  run_report.cpp)
target_include_directories(endoproto_optimise PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(endoproto_optimise SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(endoproto_optimise
  PUBLIC endoproto_formats
  PRIVATE pcl_common pcl_kdtree Threads::Threads nlohmann_json::nlohmann_json)

add_executable(endoproto-optimise main.cpp)
target_link_libraries(endoproto-optimise PRIVATE endoproto_optimise CLI11::CLI11 nlohmann_json::nlohmann_json)

# The comparison with pagmo2's genetic algorithm, for scripts/bench-optimise only.
find_package(Pagmo QUIET)
if(Pagmo_FOUND)
  add_executable(bench-optimise-pagmo bench/bench_optimise_pagmo.cpp)
  target_link_libraries(bench-optimise-pagmo PRIVATE endoproto_optimise Pagmo::pagmo CLI11::CLI11)
endif()
