#include "stages/devoxelise/mesh_measures.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <vector>

namespace endoproto {

namespace {

struct HalfEdge {
  std::int32_t a, b;  // a < b
  std::int32_t face;
  bool forward;       // the face runs a -> b
  bool operator<(const HalfEdge& o) const { return a != o.a ? a < o.a : (b != o.b ? b < o.b : face < o.face); }
};

std::int32_t find_root(std::vector<std::int32_t>& parent, std::int32_t x) {
  while (parent[static_cast<size_t>(x)] != x) {
    parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    x = parent[static_cast<size_t>(x)];
  }
  return x;
}

}  // namespace

MeshMeasures measure_mesh(const SurfaceMesh& mesh) {
  MeshMeasures mm;
  const auto nv = static_cast<std::int64_t>(mesh.vertices.size());
  mm.faces = static_cast<std::int64_t>(mesh.faces.size());
  mm.cap_faces = std::count(mesh.face_labels.begin(), mesh.face_labels.end(), 1);

  std::vector<std::uint8_t> used(static_cast<size_t>(nv), 0);
  std::vector<HalfEdge> he;
  he.reserve(mesh.faces.size() * 3);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    const Eigen::Vector3d& p0 = mesh.vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& p1 = mesh.vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& p2 = mesh.vertices[static_cast<size_t>(t[2])];
    const Eigen::Vector3d cr = (p1 - p0).cross(p2 - p0);
    mm.area_mm2 += 0.5 * cr.norm();
    mm.enclosed_volume_mm3 += p0.dot(p1.cross(p2)) / 6.0;
    const double longest = std::max({(p1 - p0).squaredNorm(), (p2 - p1).squaredNorm(), (p0 - p2).squaredNorm()});
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0] || cr.norm() <= 1e-12 * longest) ++mm.degenerate_faces;
    for (int c = 0; c < 3; ++c) {
      used[static_cast<size_t>(t[c])] = 1;
      const std::int32_t a = t[c], b = t[(c + 1) % 3];
      if (a == b) continue;
      he.push_back({std::min(a, b), std::max(a, b), static_cast<std::int32_t>(f), a < b});
    }
  }
  std::sort(he.begin(), he.end());
  for (size_t s = 0; s < he.size();) {
    size_t e = s;
    while (e < he.size() && he[e].a == he[s].a && he[e].b == he[s].b) ++e;
    const size_t n = e - s;
    ++mm.edges;
    if (n == 1) ++mm.boundary_edges;
    else if (n > 2) ++mm.nonmanifold_edges;
    else if (he[s].forward == he[s + 1].forward) ++mm.misoriented_edges;
    s = e;
  }
  for (auto u : used) mm.vertices += u;
  mm.unreferenced_vertices = nv - mm.vertices;
  mm.euler_characteristic = mm.vertices - mm.edges + mm.faces;

  // Components through shared vertices.
  std::vector<std::int32_t> parent(static_cast<size_t>(nv));
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& t : mesh.faces)
    for (int c = 1; c < 3; ++c) {
      const std::int32_t r0 = find_root(parent, t[0]), r1 = find_root(parent, t[c]);
      if (r0 != r1) parent[static_cast<size_t>(std::max(r0, r1))] = std::min(r0, r1);
    }
  for (std::int64_t v = 0; v < nv; ++v)
    if (used[static_cast<size_t>(v)] && find_root(parent, static_cast<std::int32_t>(v)) == v) ++mm.components;

  // Vertex fans: the faces around a vertex, linked when they share an edge through it, must
  // form one group.
  std::vector<std::int64_t> start(static_cast<size_t>(nv) + 1, 0);
  for (const auto& t : mesh.faces)
    for (int c = 0; c < 3; ++c) ++start[static_cast<size_t>(t[c]) + 1];
  for (std::int64_t v = 0; v < nv; ++v) start[static_cast<size_t>(v) + 1] += start[static_cast<size_t>(v)];
  std::vector<std::int32_t> incident(static_cast<size_t>(start.back()));
  {
    std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
    for (size_t f = 0; f < mesh.faces.size(); ++f)
      for (int c = 0; c < 3; ++c)
        incident[static_cast<size_t>(fill[static_cast<size_t>(mesh.faces[f][c])]++)] = static_cast<std::int32_t>(f);
  }
  std::vector<std::int32_t> local_parent;
  std::vector<std::pair<std::int32_t, std::int32_t>> spokes;  // (other vertex, local face)
  for (std::int64_t v = 0; v < nv; ++v) {
    const std::int64_t b = start[static_cast<size_t>(v)], e = start[static_cast<size_t>(v) + 1];
    const std::int64_t n = e - b;
    if (n == 0) continue;
    local_parent.resize(static_cast<size_t>(n));
    std::iota(local_parent.begin(), local_parent.end(), 0);
    spokes.clear();
    for (std::int64_t q = 0; q < n; ++q) {
      const auto& t = mesh.faces[static_cast<size_t>(incident[static_cast<size_t>(b + q)])];
      for (int c = 0; c < 3; ++c)
        if (t[c] != v) spokes.push_back({t[c], static_cast<std::int32_t>(q)});
    }
    std::sort(spokes.begin(), spokes.end());
    for (size_t s = 1; s < spokes.size(); ++s)
      if (spokes[s].first == spokes[s - 1].first) {
        const std::int32_t r0 = find_root(local_parent, spokes[s].second);
        const std::int32_t r1 = find_root(local_parent, spokes[s - 1].second);
        if (r0 != r1) local_parent[static_cast<size_t>(std::max(r0, r1))] = std::min(r0, r1);
      }
    std::int64_t groups = 0;
    for (std::int64_t q = 0; q < n; ++q)
      if (find_root(local_parent, static_cast<std::int32_t>(q)) == q) ++groups;
    if (groups > 1) ++mm.nonmanifold_vertices;
  }
  return mm;
}

}  // namespace endoproto
