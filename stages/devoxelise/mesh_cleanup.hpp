// Optional clean-up and remeshing of the duct surface (LPS, mm) with CGAL Polygon Mesh
// Processing. Off by default: the iso-surface is already closed, 2-manifold, oriented and free
// of degenerate faces; remeshing trades the marching-cubes triangles (sizes set by the grid,
// some slivers) for near-equilateral ones of a chosen edge length, reprojected onto the input
// surface. CGAL appears in mesh_cleanup.cpp only (its compile cost is tens of seconds).
#pragma once

#include <cstdint>

#include "formats/mesh.hpp"

namespace endoproto {

struct MeshCleanupOptions {
  bool remove_degenerate = true;   // collapse zero-area faces and zero-length edges
  bool orient_outward = true;      // reverse all faces if the closed mesh is inward oriented
  double remesh_edge_mm = 0.0;     // > 0: isotropic remeshing to this target edge length
  unsigned remesh_iterations = 3;
};

struct MeshCleanupReport {
  std::int64_t faces_before = 0;
  std::int64_t faces_after = 0;
  bool reoriented = false;  // faces were reversed to point out of the lumen
  bool remeshed = false;
};

// Cleans `mesh` in place. face_labels survive: edges between cap and wall faces are constraints
// of the remeshing (split and collapsed along their line, never flipped nor smoothed away), and
// new faces inherit their patch's label. vertex_normals are dropped (they would be stale).
// Throws std::runtime_error when the mesh is not a 2-manifold that CGAL's Surface_mesh accepts.
MeshCleanupReport cleanup_mesh(SurfaceMesh& mesh, const MeshCleanupOptions& options);

}  // namespace endoproto
