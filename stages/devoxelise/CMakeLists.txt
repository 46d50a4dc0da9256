# endoproto_devoxelise: MRI volume -> lumen mask, watertight surface mesh, signed-distance grid.
# Embree (narrow_band.cpp) and CGAL (mesh_cleanup.cpp) stay PRIVATE behind plain headers, so the
# stage's consumers compile with neither. CGAL is confined to its own object library because its
# target adds -frounding-math, which must not reach the numeric kernels of the other files.
add_library(endoproto_devoxelise_cgal OBJECT mesh_cleanup.cpp)
target_include_directories(endoproto_devoxelise_cgal PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_devoxelise_cgal PRIVATE endoproto_formats CGAL::CGAL)

add_library(endoproto_devoxelise STATIC
  parallel.cpp
  segment.cpp
  seeded_segment.cpp
  isosurface.cpp
  mesh_measures.cpp
  signed_distance.cpp
  narrow_band.cpp
  devoxelise.cpp
  winding_number.cpp
  surface_distance.cpp
  label_selection.cpp
  mask_level_set.cpp
  $<TARGET_OBJECTS:endoproto_devoxelise_cgal>)
target_include_directories(endoproto_devoxelise PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(endoproto_devoxelise
  PUBLIC endoproto_formats Threads::Threads
  PRIVATE embree $<LINK_ONLY:CGAL::CGAL>)

add_executable(endoproto-devoxelise main.cpp model_input.cpp)
target_link_libraries(endoproto-devoxelise PRIVATE endoproto_large_pages endoproto_devoxelise endoproto_cli CLI11::CLI11
                      nlohmann_json::nlohmann_json)

# Warm, kernel-by-kernel timings for scripts/bench-devoxelise.
if(ENDOPROTO_BUILD_BENCHMARKS)
  add_executable(endoproto-bench-devoxelise bench_devoxelise.cpp)
  target_link_libraries(endoproto-bench-devoxelise PRIVATE endoproto_large_pages endoproto_devoxelise CLI11::CLI11
                        nlohmann_json::nlohmann_json)
endif()
