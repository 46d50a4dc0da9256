// The duct's wall as the page's 3D view receives it (GET /mesh.bin), once per page load:
// little-endian, "EPM1", uint32 vertex count V, uint32 triangle count T, V x 3 float32
// positions (LPS mm), T x 3 uint32 vertex indices. A mesh of more than max_triangles is first
// decimated by vertex clustering on a uniform grid (cells grown until it fits), which keeps the
// duct's shape to about a cell's size: the 3D view is for orientation, the head camera renders
// the full mesh.
#pragma once

#include <cstddef>
#include <string>

#include "formats/mesh.hpp"

namespace endoproto::navigate {

// The mesh decimated to at most max_triangles (itself when it has no more), degenerate
// triangles dropped.
SurfaceMesh decimated_mesh(const SurfaceMesh& mesh, std::size_t max_triangles);

std::string mesh_message(const SurfaceMesh& mesh, std::size_t max_triangles = 60000);

}  // namespace endoproto::navigate
