# endoproto_centreline: centreline tree with radii from a signed distance grid, and the metrics
# that compare two centrelines. PCL (kd-tree) stays inside metrics.cpp.
add_library(endoproto_centreline STATIC
  lumen_voxels.cpp
  minimal_paths.cpp
  duct_ends.cpp
  centring.cpp
  polyline_ops.cpp
  find_ends.cpp
  path_tree.cpp
  centre_paths.cpp
  path_ends.cpp
  junctions.cpp
  branch_radii.cpp
  extract_centreline.cpp
  metrics.cpp)
target_include_directories(endoproto_centreline PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(endoproto_centreline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(endoproto_centreline
  PUBLIC endoproto_formats
  PRIVATE pcl_common pcl_kdtree Threads::Threads)

add_executable(endoproto-centreline main.cpp)
target_link_libraries(endoproto-centreline PRIVATE endoproto_large_pages endoproto_centreline endoproto_cli nlohmann_json::nlohmann_json)

add_executable(endoproto-compare-centrelines compare_main.cpp)
target_link_libraries(endoproto-compare-centrelines PRIVATE endoproto_large_pages endoproto_centreline endoproto_cli nlohmann_json::nlohmann_json)
