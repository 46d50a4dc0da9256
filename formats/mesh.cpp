#include "formats/mesh.hpp"

#include <string>

#include "formats/error.hpp"

namespace endoproto {

void validate_mesh(const SurfaceMesh& m, std::string_view where) {
  const auto nv = static_cast<std::int64_t>(m.vertices.size());
  for (size_t v = 0; v < m.vertices.size(); ++v)
    if (!m.vertices[v].allFinite()) fail(where, "points", "vertex " + std::to_string(v) + " is not finite");
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (int c = 0; c < 3; ++c)
      if (m.faces[f][c] < 0 || m.faces[f][c] >= nv)
        fail(where, "faces",
             "face " + std::to_string(f) + " refers to vertex " + std::to_string(m.faces[f][c]) +
                 " of " + std::to_string(nv));
  if (!m.face_labels.empty() && m.face_labels.size() != m.faces.size())
    fail(where, "face labels", std::to_string(m.face_labels.size()) + " labels for " +
                                   std::to_string(m.faces.size()) + " faces");
  if (!m.face_groups.empty() && m.face_groups.size() != m.faces.size())
    fail(where, "face groups", std::to_string(m.face_groups.size()) + " ids for " +
                                   std::to_string(m.faces.size()) + " faces");
  if (!m.vertex_normals.empty() && m.vertex_normals.size() != m.vertices.size())
    fail(where, "normals", std::to_string(m.vertex_normals.size()) + " normals for " +
                               std::to_string(m.vertices.size()) + " vertices");
}

void convert_mesh_frame(SurfaceMesh& m, bool flip_xy) {
  if (!flip_xy) return;
  for (auto& v : m.vertices) { v.x() = -v.x(); v.y() = -v.y(); }
  for (auto& n : m.vertex_normals) { n.x() = -n.x(); n.y() = -n.y(); }
}

}  // namespace endoproto
