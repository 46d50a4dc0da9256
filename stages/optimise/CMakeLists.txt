# endoproto_optimise: the genetic algorithm engine, the level-1 (geometric) objective, the
# mechanical levels 2 and 3 over the simulate library (in-process), and the thin
# endoproto-optimise. PCL (kd-tree) stays inside polyline_distance.cpp.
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
  mechanical_genes.cpp
  mechanical_task.cpp
  mechanical_objective.cpp
  mechanical_population.cpp
  run_report.cpp
  ga_bytes.cpp
  checkpoint_file.cpp
  run_memory.cpp
  cohort_cases.cpp
  cohort_objective.cpp)
target_include_directories(endoproto_optimise PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(endoproto_optimise SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(endoproto_optimise
  PUBLIC endoproto_formats endoproto_simulate
  PRIVATE pcl_common pcl_kdtree Threads::Threads nlohmann_json::nlohmann_json)

# How the program runs the search: memory budget, checkpoints and MPI ranks. MPI (Debian's Open
# MPI) is linked here only, and initialised only under a launcher; without it the program runs on
# one process and refuses a launch by mpirun.
find_package(MPI COMPONENTS C QUIET)
if(MPI_C_FOUND)
  add_library(endoproto_optimise_run STATIC run_control.cpp mpi_run.cpp)
  target_link_libraries(endoproto_optimise_run PRIVATE MPI::MPI_C)
  # The C API only: mpi.h would otherwise pull in the deprecated C++ bindings (libmpi_cxx).
  target_compile_definitions(endoproto_optimise_run PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
else()
  message(STATUS "endoproto-optimise: no MPI (libopenmpi-dev): one process only")
  add_library(endoproto_optimise_run STATIC run_control.cpp mpi_run_none.cpp)
endif()
target_link_libraries(endoproto_optimise_run PUBLIC endoproto_optimise endoproto_cli)
target_compile_definitions(endoproto_optimise_run PRIVATE ENDOPROTO_VERSION="${PROJECT_VERSION}")

add_executable(endoproto-optimise main.cpp)
target_link_libraries(endoproto-optimise PRIVATE endoproto_large_pages endoproto_optimise_run endoproto_optimise endoproto_cli CLI11::CLI11 nlohmann_json::nlohmann_json)
endoproto_solver_lto_program(endoproto-optimise)

# The CLI tests run the executables (endoproto-simulate replays a best design): build them first.
# Deferred to the end of the configuration, when the test targets exist.
function(endoproto_optimise_cli_test_dependency)
  foreach(t test_optimise_cli test_mechanical_cli test_cohort_cli)
    if(TARGET ${t})
      add_dependencies(${t} endoproto-optimise)
      if(TARGET endoproto-simulate)
        add_dependencies(${t} endoproto-simulate)
      endif()
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL endoproto_optimise_cli_test_dependency)

# The comparison with pagmo2's genetic algorithm, for scripts/bench-optimise only.
find_package(Pagmo QUIET)
if(Pagmo_FOUND AND ENDOPROTO_BUILD_BENCHMARKS)
  add_executable(bench-optimise-pagmo bench/bench_optimise_pagmo.cpp)
  target_link_libraries(bench-optimise-pagmo PRIVATE endoproto_large_pages endoproto_optimise Pagmo::pagmo CLI11::CLI11)
endif()
