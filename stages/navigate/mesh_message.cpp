#include "stages/navigate/mesh_message.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unordered_map>

namespace endoproto::navigate {
namespace {

// Vertex clustering on cells of side `cell` mm: each cell's vertices merge into their mean.
SurfaceMesh cluster(const SurfaceMesh& m, const Eigen::Vector3d& lo, double cell) {
  std::unordered_map<std::uint64_t, std::int32_t> cell_index;
  std::vector<std::int32_t> remap(m.vertices.size());
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> n;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    const Eigen::Vector3d c = ((m.vertices[i] - lo) / cell).array().floor();
    const std::uint64_t key = (static_cast<std::uint64_t>(c.x()) << 42) | (static_cast<std::uint64_t>(c.y()) << 21) |
                              static_cast<std::uint64_t>(c.z());
    auto [it, added] = cell_index.try_emplace(key, static_cast<std::int32_t>(sum.size()));
    if (added) {
      sum.push_back(Eigen::Vector3d::Zero());
      n.push_back(0);
    }
    sum[static_cast<std::size_t>(it->second)] += m.vertices[i];
    ++n[static_cast<std::size_t>(it->second)];
    remap[i] = it->second;
  }
  SurfaceMesh out;
  out.vertices.resize(sum.size());
  for (std::size_t i = 0; i < sum.size(); ++i) out.vertices[i] = sum[i] / n[i];
  for (const auto& f : m.faces) {
    const std::array<std::int32_t, 3> g{remap[static_cast<std::size_t>(f[0])], remap[static_cast<std::size_t>(f[1])],
                                        remap[static_cast<std::size_t>(f[2])]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) out.faces.push_back(g);
  }
  return out;
}

}  // namespace

SurfaceMesh decimated_mesh(const SurfaceMesh& mesh, std::size_t max_triangles) {
  if (mesh.faces.size() <= max_triangles || mesh.vertices.empty()) {
    SurfaceMesh copy;
    copy.vertices = mesh.vertices;
    copy.faces = mesh.faces;
    return copy;
  }
  Eigen::AlignedBox3d box;
  for (const auto& v : mesh.vertices) box.extend(v);
  const double diagonal = std::max(box.diagonal().norm(), 1e-9);
  // A closed surface of T triangles over an area A has edges of about sqrt(A / T): start from the
  // cell that would give max_triangles on a box-sized surface and grow by 25 % until it fits
  // (a 21-bit cell index per axis bounds the finest cell).
  double cell = std::max(diagonal / std::sqrt(static_cast<double>(max_triangles)), diagonal / 2.0e6);
  for (;;) {
    SurfaceMesh out = cluster(mesh, box.min(), cell);
    if (out.faces.size() <= max_triangles) return out;
    cell *= 1.25;
  }
}

std::string mesh_message(const SurfaceMesh& mesh, std::size_t max_triangles) {
  const SurfaceMesh m = decimated_mesh(mesh, max_triangles);
  const std::uint32_t nv = static_cast<std::uint32_t>(m.vertices.size());
  const std::uint32_t nt = static_cast<std::uint32_t>(m.faces.size());
  std::string out(12 + 12 * static_cast<std::size_t>(nv) + 12 * static_cast<std::size_t>(nt), '\0');
  char* p = out.data();
  std::memcpy(p, "EPM1", 4);
  std::memcpy(p + 4, &nv, 4);
  std::memcpy(p + 8, &nt, 4);
  p += 12;
  for (const auto& v : m.vertices)
    for (int k = 0; k < 3; ++k) {
      const float x = static_cast<float>(v[k]);
      std::memcpy(p, &x, 4);
      p += 4;
    }
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = static_cast<std::uint32_t>(f[static_cast<std::size_t>(k)]);
      std::memcpy(p, &i, 4);
      p += 4;
    }
  return out;
}

}  // namespace endoproto::navigate
