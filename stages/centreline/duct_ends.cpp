#include "stages/centreline/duct_ends.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "stages/centreline/centring.hpp"

namespace endoproto {

const char* end_kind_name(EndKind k) {
  switch (k) {
    case EndKind::Opening: return "opening";
    case EndKind::Cap: return "cap";
    case EndKind::Blind: return "blind";
    case EndKind::Given: return "given";
  }
  return "?";
}

std::int32_t nearest_lumen_voxel(const DistanceGrid& grid, const LumenVoxels& lumen,
                                 const Eigen::Vector3d& p, double radius_mm) {
  const ImageGeometry& g = grid.geometry;
  if (!p.allFinite() || !(radius_mm >= 0.0)) return -1;
  const Eigen::Vector3d u = g.index_from_world(p);
  std::int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    const double r = radius_mm / g.spacing_mm[a] + 1.0;
    lo[a] = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::floor(u[a] - r)));
    hi[a] = std::min<std::int64_t>(g.size[a] - 1, static_cast<std::int64_t>(std::ceil(u[a] + r)));
    if (lo[a] > hi[a]) return -1;
  }
  std::int32_t best = -1;
  double best_d = radius_mm;
  for (std::int64_t k = lo[2]; k <= hi[2]; ++k)
    for (std::int64_t j = lo[1]; j <= hi[1]; ++j)
      for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
        const std::int32_t v = lumen.id(i, j, k);
        if (v < 0) continue;
        const double d = (g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k))) - p).norm();
        if (d <= best_d) {
          best_d = d;
          best = v;
        }
      }
  return best;
}

namespace {

// One opening per cluster of lumen voxels within a voxel of the border. Its section is measured
// in the plane one voxel in from the face the cluster touches most (the face itself may be
// extrapolated data, or the padding beyond a devoxelised scan, where the depth of the scan's last
// voxels is only the half voxel to the cap): the circle fitted to the wall there gives the
// opening's centre and radius.
std::vector<DuctEnd> border_clusters(const DistanceGrid& grid, const LumenVoxels& lumen) {
  const ImageGeometry& g = grid.geometry;
  std::vector<DuctEnd> ends;
  const std::int64_t n = lumen.count();
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  const Neighbourhood nb = make_neighbourhood(lumen.size, Eigen::Vector3d::Ones());
  std::vector<std::int32_t> stack, members;
  for (std::int32_t seed = 0; seed < n; ++seed) {
    if (seen[seed] || !lumen.near_border(seed)) continue;
    DuctEnd e;
    e.kind = EndKind::Opening;
    members.clear();
    seen[seed] = 1;
    stack.push_back(seed);
    std::int64_t face_count[6] = {0, 0, 0, 0, 0, 0};
    while (!stack.empty()) {
      const std::int32_t v = stack.back();
      stack.pop_back();
      members.push_back(v);
      const auto ijk = lumen.index(v);
      for (int a = 0; a < 3; ++a) {
        face_count[2 * a] += ijk[a] <= 1;
        face_count[2 * a + 1] += ijk[a] >= lumen.size[a] - 2;
      }
      for_each_lumen_neighbour(lumen, nb, v, [&](std::int32_t w, int) {
        if (!seen[w] && lumen.near_border(w)) {
          seen[w] = 1;
          stack.push_back(w);
        }
      });
    }
    e.border_voxels = static_cast<std::int64_t>(members.size());
    const int face = static_cast<int>(std::max_element(face_count, face_count + 6) - face_count);
    const int axis = face / 2;
    const std::int64_t layer = face % 2 == 0 ? std::min<std::int64_t>(1, lumen.size[axis] - 1)
                                             : std::max<std::int64_t>(0, lumen.size[axis] - 2);
    // Centroid of the cluster's voxels in that layer (all of them if the layer holds none).
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::int64_t in_layer = 0;
    for (int pass = 0; pass < 2 && in_layer == 0; ++pass)
      for (const std::int32_t v : members) {
        const auto ijk = lumen.index(v);
        if (pass == 0 && ijk[axis] != layer) continue;
        sum += g.world_from_index(Eigen::Vector3d(double(ijk[0]), double(ijk[1]), double(ijk[2])));
        ++in_layer;
      }
    e.position_mm = sum / double(in_layer);
    double area = double(in_layer);
    for (int a = 0; a < 3; ++a)
      if (a != axis) area *= g.spacing_mm[a];
    e.radius_mm = std::sqrt(area / M_PI);
    const Eigen::Vector3d normal = g.direction.col(axis);
    const CrossSection cs = centre_cross_section(grid, e.position_mm, normal, e.radius_mm, 3);
    if (cs.ok) {
      e.position_mm = cs.centre;
      e.radius_mm = cs.radius_mm;
    }
    e.voxel = nearest_lumen_voxel(grid, lumen, e.position_mm, e.radius_mm + 2.0 * g.spacing_mm.maxCoeff());
    if (e.voxel < 0) e.voxel = members.front();
    ends.push_back(e);
  }
  return ends;
}

std::vector<DuctEnd> mesh_caps(const DistanceGrid& grid, const LumenVoxels& lumen, const SurfaceMesh& mesh,
                               std::vector<std::string>& notes) {
  std::vector<DuctEnd> ends;
  if (mesh.face_labels.size() != mesh.faces.size()) return ends;
  const std::size_t nv = mesh.vertices.size();
  std::vector<std::int32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto valid = [&](const std::array<std::int32_t, 3>& f) {
    for (int c = 0; c < 3; ++c)
      if (f[c] < 0 || static_cast<std::size_t>(f[c]) >= nv) return false;
    return true;
  };
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (mesh.face_labels[f] != 1 || !valid(mesh.faces[f])) continue;
    const auto& t = mesh.faces[f];
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  struct Acc { Eigen::Vector3d weighted = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero(); double area = 0.0; };
  std::vector<std::int32_t> cluster_of(nv, -1);
  std::vector<Acc> acc;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (mesh.face_labels[f] != 1 || !valid(mesh.faces[f])) continue;
    const auto& t = mesh.faces[f];
    const std::int32_t root = find(t[0]);
    if (cluster_of[root] < 0) {
      cluster_of[root] = static_cast<std::int32_t>(acc.size());
      acc.emplace_back();
    }
    Acc& a = acc[cluster_of[root]];
    const Eigen::Vector3d &p0 = mesh.vertices[t[0]], &p1 = mesh.vertices[t[1]], &p2 = mesh.vertices[t[2]];
    const Eigen::Vector3d cr = (p1 - p0).cross(p2 - p0);  // counter-clockwise from outside: outward
    const double area = 0.5 * cr.norm();
    a.area += area;
    a.weighted += area * (p0 + p1 + p2) / 3.0;
    a.normal += 0.5 * cr;
  }
  const double h = grid.geometry.spacing_mm.minCoeff();
  for (std::size_t c = 0; c < acc.size(); ++c) {
    if (!(acc[c].area > 0.0)) continue;
    DuctEnd e;
    e.kind = EndKind::Cap;
    e.position_mm = acc[c].weighted / acc[c].area;
    e.normal = acc[c].normal.norm() > 0.0 ? Eigen::Vector3d(acc[c].normal.normalized()) : Eigen::Vector3d::Zero();
    e.radius_mm = std::sqrt(acc[c].area / M_PI);
    e.voxel = nearest_lumen_voxel(grid, lumen, e.position_mm, e.radius_mm + 2.0 * h);
    if (e.voxel < 0) {
      notes.push_back("mesh cap " + std::to_string(c) + " has no lumen voxel near its centre: ignored");
      continue;
    }
    ends.push_back(e);
  }
  return ends;
}

}  // namespace

std::vector<DuctEnd> find_openings(const DistanceGrid& grid, const LumenVoxels& lumen,
                                   const SurfaceMesh* mesh, std::vector<std::string>& notes) {
  std::vector<DuctEnd> border = border_clusters(grid, lumen);
  if (!mesh) return border;
  std::vector<DuctEnd> ends = mesh_caps(grid, lumen, *mesh, notes);
  const double h = grid.geometry.spacing_mm.minCoeff();
  const std::size_t caps = ends.size();
  for (const DuctEnd& b : border) {
    bool same = false;
    for (std::size_t c = 0; c < caps; ++c)
      same = same || (b.position_mm - ends[c].position_mm).norm() <= ends[c].radius_mm + 2.0 * h;
    if (!same) ends.push_back(b);
  }
  return ends;
}

}  // namespace endoproto
