// Surface models in: the distance grid of a mesh (surface_distance.hpp) and the winding number
// that signs it (winding_number.hpp), against analytic shapes, brute-force distances to the
// mesh, ray parity (an independent inside test) and the real VMTK aorta surfaces.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "devoxelise_test_support.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/devoxelise/surface_distance.hpp"
#include "stages/devoxelise/winding_number.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace devox_test;

namespace {

// Icosahedron subdivided `levels` times and projected onto the sphere of `radius` about c,
// counter-clockwise seen from outside.
SurfaceMesh icosphere(double radius, int levels, const Vector3d& c = Vector3d(0.3, -0.2, 0.1)) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                             {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<std::int32_t, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                                {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                                {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                                {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[static_cast<size_t>(a)] + v[static_cast<size_t>(b)]).normalized());
      return mid[key] = static_cast<int>(v.size() - 1);
    };
    std::vector<std::array<std::int32_t, 3>> g;
    for (const auto& t3 : f) {
      const int a = middle(t3[0], t3[1]), b = middle(t3[1], t3[2]), d = middle(t3[2], t3[0]);
      g.push_back({t3[0], a, d});
      g.push_back({t3[1], b, a});
      g.push_back({t3[2], d, b});
      g.push_back({a, b, d});
    }
    f = std::move(g);
  }
  SurfaceMesh m;
  for (const auto& p : v) m.vertices.push_back(c + radius * p);
  m.faces = f;
  return m;
}

// Open cylinder (no caps) of radius r about the z axis from z = 0 to z = length, outward.
SurfaceMesh open_cylinder(double r, double length, int segments, int rings) {
  SurfaceMesh m;
  for (int k = 0; k <= rings; ++k)
    for (int s = 0; s < segments; ++s) {
      const double a = 2.0 * M_PI * s / segments;
      m.vertices.push_back({r * std::cos(a), r * std::sin(a), length * k / rings});
    }
  for (int k = 0; k < rings; ++k)
    for (int s = 0; s < segments; ++s) {
      const int a = k * segments + s, b = k * segments + (s + 1) % segments;
      m.faces.push_back({a, b, b + segments});
      m.faces.push_back({a, b + segments, a + segments});
    }
  return m;
}

Vector3d grid_point(const ImageGeometry& G, std::int64_t n) {
  return G.world_from_index(Vector3d(double(n % G.size[0]), double((n / G.size[0]) % G.size[1]),
                                     double(n / (G.size[0] * G.size[1]))));
}

// Inside by ray parity along +x, for every grid point at once: each triangle is crossed by the
// grid rows its (y, z) box covers; a point is inside when an odd number of crossings lie beyond
// it. Independent of the winding number and the pseudo-normals; the mesh must be closed.
std::vector<std::uint8_t> ray_parity_inside(const SurfaceMesh& m, const ImageGeometry& G) {
  const std::int64_t nx = G.size[0], ny = G.size[1], nz = G.size[2];
  std::vector<std::vector<double>> crossings(static_cast<size_t>(ny * nz));
  for (const auto& f : m.faces) {
    const Vector3d& a = m.vertices[static_cast<size_t>(f[0])];
    const Vector3d& b = m.vertices[static_cast<size_t>(f[1])];
    const Vector3d& c = m.vertices[static_cast<size_t>(f[2])];
    const Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const auto j0 = std::max<std::int64_t>(0, std::int64_t(std::ceil((lo.y() - G.origin_mm.y()) / G.spacing_mm.y())));
    const auto j1 = std::min<std::int64_t>(ny - 1, std::int64_t(std::floor((hi.y() - G.origin_mm.y()) / G.spacing_mm.y())));
    const auto k0 = std::max<std::int64_t>(0, std::int64_t(std::ceil((lo.z() - G.origin_mm.z()) / G.spacing_mm.z())));
    const auto k1 = std::min<std::int64_t>(nz - 1, std::int64_t(std::floor((hi.z() - G.origin_mm.z()) / G.spacing_mm.z())));
    for (std::int64_t k = k0; k <= k1; ++k)
      for (std::int64_t j = j0; j <= j1; ++j) {
        const double y = G.origin_mm.y() + j * G.spacing_mm.y(), z = G.origin_mm.z() + k * G.spacing_mm.z();
        auto edge = [&](const Vector3d& p, const Vector3d& q) {
          return (q.y() - p.y()) * (z - p.z()) - (q.z() - p.z()) * (y - p.y());
        };
        const double u = edge(b, c), v = edge(c, a), w = edge(a, b);
        if (!((u > 0 && v > 0 && w > 0) || (u < 0 && v < 0 && w < 0))) continue;
        const double x = (u * a.x() + v * b.x() + w * c.x()) / (u + v + w);
        crossings[static_cast<size_t>(j + ny * k)].push_back(x);
      }
  }
  std::vector<std::uint8_t> inside(static_cast<size_t>(G.voxel_count()), 0);
  for (std::int64_t row = 0; row < ny * nz; ++row) {
    auto& xs = crossings[static_cast<size_t>(row)];
    std::sort(xs.begin(), xs.end());
    size_t beyond = 0;
    for (std::int64_t i = 0; i < nx; ++i) {
      const double x = G.origin_mm.x() + i * G.spacing_mm.x();
      while (beyond < xs.size() && xs[beyond] <= x) ++beyond;
      inside[static_cast<size_t>(row * nx + i)] = static_cast<std::uint8_t>((xs.size() - beyond) % 2);
    }
  }
  return inside;
}

// Every grid point farther than `skip_mm` from the wall has the sign of `inside`; returns the
// number of points that do not.
std::int64_t sign_mismatches(const DistanceGrid& g, const std::vector<std::uint8_t>& inside, double skip_mm) {
  std::int64_t bad = 0;
  for (size_t n = 0; n < inside.size(); ++n)
    if (std::abs(g.distance_mm[n]) > skip_mm && (g.distance_mm[n] < 0.0f) != (inside[n] != 0)) ++bad;
  return bad;
}

// Largest error of the band's values against the brute-force signed distance to `mesh`, over
// every `stride`-th band point.
double band_error(const DistanceGrid& g, const SurfaceMesh& mesh, double band_mm, int stride) {
  double worst = 0.0;
  int seen = 0;
  for (size_t n = 0; n < g.distance_mm.size(); ++n) {
    const double d = g.distance_mm[n];
    if (std::abs(d) > band_mm || seen++ % stride) continue;
    const Vector3d p = grid_point(g.geometry, static_cast<std::int64_t>(n));
    worst = std::max(worst, std::abs(std::abs(d) - brute_mesh_distance(mesh, p)));
  }
  return worst;
}

fs::path data(const char* name) { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta" / name; }

bool have(const fs::path& p) {
  if (fs::exists(p)) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << p;
  return false;
}

}  // namespace

TEST(WindingNumber, HierarchicalMatchesTheExactSumAroundASphere) {
  const SurfaceMesh m = icosphere(10.0, 4);  // 5120 faces
  const WindingNumber fast(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-16.0, 16.0);
  double worst = 0.0;
  for (int s = 0; s < 400; ++s) {
    const Vector3d p(u(rng), u(rng), u(rng));
    const double exact = winding_number(m, p);
    worst = std::max(worst, std::abs(fast.at(p) - exact));
    // Off the surface the exact value is 0 or 1.
    const double r = (p - Vector3d(0.3, -0.2, 0.1)).norm();
    if (std::abs(r - 10.0) > 0.1) { EXPECT_NEAR(exact, r < 10.0 ? 1.0 : 0.0, 1e-9); }
  }
  // Far field with beta = 2: measured 0.065 here; the side needs only < 0.5.
  EXPECT_LT(worst, 0.1);
}

TEST(SurfaceDistance, SphereMeshGridIsExactInTheBandAndSignedEverywhere) {
  const SurfaceMesh m = icosphere(10.0, 4);
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.boundary_loops, 0);
  EXPECT_FALSE(r.report.reoriented);
  // Exact distance to the mesh in the band, up to float32 storage (1e-5 mm at 20 mm).
  EXPECT_LT(band_error(r.grid, m, r.report.band_mm, 5), 1e-4);
  // Beyond the band the EDT's upper bound stays within a fraction of a voxel of the sphere's
  // distance (the mesh lies within the chord sagitta, 0.03 mm, of the sphere).
  const ImageGeometry& G = r.grid.geometry;
  double worst = 0.0;
  std::int64_t wrong_side = 0;
  for (std::int64_t n = 0; n < G.voxel_count(); ++n) {
    const double exact = sphere_sdf(grid_point(G, n), Vector3d(0.3, -0.2, 0.1), 10.0);
    const double d = r.grid.distance_mm[static_cast<size_t>(n)];
    worst = std::max(worst, std::abs(d - exact));
    if (std::abs(exact) > 0.05 && (d < 0) != (exact < 0)) ++wrong_side;
  }
  EXPECT_EQ(wrong_side, 0);
  EXPECT_LT(worst, 0.25);
}

TEST(SurfaceDistance, ModelInCentimetresGivesTheGridOfTheModelInMillimetres) {
  const SurfaceMesh mm = icosphere(8.0, 3);
  SurfaceMesh cm = mm;
  for (auto& v : cm.vertices) v /= 10.0;
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.6;
  const SurfaceModelResult a = surface_model_distance(mm, p);
  p.unit_mm = 10.0;
  const SurfaceModelResult b = surface_model_distance(cm, p);
  ASSERT_EQ(a.grid.geometry.size, b.grid.geometry.size);
  EXPECT_LT((a.grid.geometry.origin_mm - b.grid.geometry.origin_mm).norm(), 1e-9);
  double worst = 0.0;
  for (size_t n = 0; n < a.grid.distance_mm.size(); ++n)
    worst = std::max(worst, double(std::abs(a.grid.distance_mm[n] - b.grid.distance_mm[n])));
  EXPECT_LT(worst, 1e-5);  // the same model up to the rounding of x / 10 * 10
}

TEST(SurfaceDistance, OpenCylinderIsCappedAtItsEndsWithCapLabels) {
  const SurfaceMesh m = open_cylinder(5.0, 30.0, 64, 30);
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_EQ(r.report.boundary_loops, 2);
  EXPECT_EQ(r.report.loops_capped, 2);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.mesh.cap_faces, 2 * 64);
  // Volume of the 64-gon prism.
  EXPECT_NEAR(r.report.mesh.enclosed_volume_mm3, 0.5 * 64 * 25.0 * std::sin(2 * M_PI / 64) * 30.0, 1e-6);
  const ImageGeometry& G = r.grid.geometry;
  double worst = 0.0;
  std::int64_t wrong_side = 0;
  for (std::int64_t n = 0; n < G.voxel_count(); ++n) {
    const Vector3d q = grid_point(G, n);
    const double rho = std::hypot(q.x(), q.y());
    // Exact distance to the prism's cross-section is within the sagitta 5 (1 - cos(pi / 64)) =
    // 0.006 mm of the round cylinder's; the caps are flat.
    const double radial = rho - 5.0, axial = std::max(-q.z(), q.z() - 30.0);
    const double exact = radial > 0 || axial > 0 ? std::hypot(std::max(radial, 0.0), std::max(axial, 0.0))
                                                 : std::max(radial, axial);
    const double d = r.grid.distance_mm[static_cast<size_t>(n)];
    // Inside the band (a margin off its edge, where grid points lie exactly at band_mm from a cap).
    if (std::abs(exact) < r.report.band_mm - 0.01) worst = std::max(worst, std::abs(d - exact));
    if (std::abs(exact) > 0.05 && (d < 0) != (exact < 0)) ++wrong_side;
  }
  EXPECT_EQ(wrong_side, 0);
  EXPECT_LT(worst, 0.01);
}

TEST(SurfaceDistance, UnweldedSeamAndSmallHoleDoNotFlipTheSign) {
  // A sphere torn along two quarter meridians (the faces of one quarter get their own copies of
  // their vertices, 1e-4 mm apart: a seam left unwelded, whose loop is long and not flat, so it
  // stays open), and three faces removed (a small hole, patched).
  SurfaceMesh m = icosphere(10.0, 4);
  const Vector3d c(0.3, -0.2, 0.1);
  std::map<std::int32_t, std::int32_t> copy;
  for (auto& f : m.faces) {
    const Vector3d g = (m.vertices[size_t(f[0])] + m.vertices[size_t(f[1])] + m.vertices[size_t(f[2])]) / 3.0;
    if (!(g.y() > c.y() && g.z() > c.z())) continue;
    for (auto& v : f) {
      auto it = copy.find(v);
      if (it == copy.end()) {
        m.vertices.push_back(m.vertices[size_t(v)] + Vector3d(1e-4, 0, 0));
        it = copy.emplace(v, std::int32_t(m.vertices.size() - 1)).first;
      }
      v = it->second;
    }
  }
  m.faces.erase(m.faces.begin() + 100, m.faces.begin() + 103);
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_GE(r.report.loops_left_open, 1);
  const ImageGeometry& G = r.grid.geometry;
  std::int64_t wrong_side = 0;
  for (std::int64_t n = 0; n < G.voxel_count(); ++n) {
    const double exact = sphere_sdf(grid_point(G, n), c, 10.0);
    const double d = r.grid.distance_mm[static_cast<size_t>(n)];
    if (std::abs(exact) > 0.05 && (d < 0) != (exact < 0)) ++wrong_side;
  }
  EXPECT_EQ(wrong_side, 0);
}

TEST(SurfaceDistance, AnOpenSheetIsRefusedAsEnclosingNoVolume) {
  SurfaceMesh plane;
  for (int j = 0; j <= 10; ++j)
    for (int i = 0; i <= 10; ++i) plane.vertices.push_back({double(i), double(j), 0.0});
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i) {
      const int a = j * 11 + i;
      plane.faces.push_back({a, a + 1, a + 12});
      plane.faces.push_back({a, a + 12, a + 11});
    }
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  p.where = "plane.stl";
  try {
    surface_model_distance(plane, p);
    FAIL() << "a plane was accepted";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.where(), "plane.stl");
    EXPECT_EQ(e.field(), "winding number");
  }
}

TEST(SurfaceDistance, VmtkAortaSurfaceGivesTheExactDistanceAndTheRaySign) {
  if (!have(data("aorta-surface.vtp"))) GTEST_SKIP();
  MeshReadOptions ro;
  ro.file_frame = Frame::RAS;  // the README of vmtk-aorta
  const SurfaceMesh m = read_mesh(data("aorta-surface.vtp"), ro);
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.mesh.genus(), 0);
  // The done criterion: within 0.02 mm of the exact distance in the band (measured: 1e-5,
  // float32 storage); the sign of every grid point that of ray parity on the model.
  EXPECT_LT(band_error(r.grid, r.mesh, r.report.band_mm, 40), 0.02);
  EXPECT_EQ(sign_mismatches(r.grid, ray_parity_inside(r.mesh, r.grid.geometry), 1e-4), 0);
}

TEST(SurfaceDistance, AortaWithOpenEndsIsCappedAtItsThreeOpeningsAndSignedRight) {
  if (!have(data("aorta-surface-open-ends.stl")) || !have(data("aorta-surface.vtp"))) GTEST_SKIP();
  MeshReadOptions ro;
  ro.file_frame = Frame::RAS;
  const SurfaceMesh open = read_mesh(data("aorta-surface-open-ends.stl"), ro);
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(open, p);
  EXPECT_EQ(r.report.boundary_loops, 3);
  EXPECT_EQ(r.report.loops_capped, 3);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.mesh.components, 1);
  EXPECT_GT(r.report.mesh.cap_faces, 0);
  EXPECT_LT(band_error(r.grid, r.mesh, r.report.band_mm, 40), 0.02);
  EXPECT_EQ(sign_mismatches(r.grid, ray_parity_inside(r.mesh, r.grid.geometry), 1e-4), 0);
  // Independently of the caps: farther than 15 mm from every cap (the lumen's radius is at most
  // 7.6 mm), the side is the closed VMTK surface's.
  const SurfaceMesh closed = read_mesh(data("aorta-surface.vtp"), ro);
  const std::vector<std::uint8_t> inside = ray_parity_inside(closed, r.grid.geometry);
  std::vector<Vector3d> cap_points;
  for (size_t f = 0; f < r.mesh.faces.size(); ++f)
    if (r.mesh.face_labels[f] == 1) cap_points.push_back(r.mesh.vertices[size_t(r.mesh.faces[f][2])]);
  std::int64_t compared = 0, wrong_side = 0;
  for (std::int64_t n = 0; n < r.grid.geometry.voxel_count(); ++n) {
    const double d = r.grid.distance_mm[size_t(n)];
    if (std::abs(d) < 0.1) continue;
    const Vector3d q = grid_point(r.grid.geometry, n);
    bool near_cap = false;
    for (const auto& c : cap_points) near_cap = near_cap || (q - c).norm() < 15.0;
    if (near_cap) continue;
    ++compared;
    wrong_side += (d < 0) != (inside[size_t(n)] != 0);
  }
  EXPECT_GT(compared, 100000);
  EXPECT_EQ(wrong_side, 0);
}

TEST(SurfaceDistance, ClosedPiecesBesideTheLargestAreDroppedOpenOnesKept) {
  // A sphere of radius 10 mm, a closed debris sphere of 2 mm 30 mm away, and an open saddle-shaped
  // flap (its rim of 24 edges is not flat: left open) beside it: the debris goes, the flap stays,
  // the lumen is the big sphere's.
  SurfaceMesh m = icosphere(10.0, 3);
  const SurfaceMesh debris = icosphere(2.0, 1, Vector3d(30, 0, 0));
  const auto base = static_cast<std::int32_t>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), debris.vertices.begin(), debris.vertices.end());
  for (auto f : debris.faces) m.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  const auto flap = static_cast<std::int32_t>(m.vertices.size());
  for (int j = 0; j <= 6; ++j)
    for (int i = 0; i <= 6; ++i) {
      const double x = i - 3.0, y = j - 3.0;
      m.vertices.push_back(Vector3d(x, 20.0 + y, 0.3 * (x * x - y * y)));
    }
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 6; ++i) {
      const std::int32_t a = flap + j * 7 + i;
      m.faces.push_back({a, a + 1, a + 8});
      m.faces.push_back({a, a + 8, a + 7});
    }
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_EQ(r.report.pieces_dropped, 1);
  EXPECT_EQ(r.report.mesh.components, 2);  // the sphere and the flap
  EXPECT_GT(r.grid.distance(Vector3d(30, 0, 0)), 0.0);   // the debris' inside is outside now
  EXPECT_NEAR(r.grid.distance(Vector3d(0.3, -0.2, 0.1)), -10.0, 0.1);
}

TEST(SurfaceDistance, FlatFaceGroupsOfTheModelAreItsCaps) {
  // A cylinder closed by its own caps as a SimVascular model gives it: ModelFaceID 1 on the wall,
  // 2 and 3 on the caps (read from .vtp and .vtk cell data into face_groups).
  SurfaceMesh m = open_cylinder(5.0, 30.0, 32, 10);
  m.face_groups.assign(m.faces.size(), 1);
  for (int end = 0; end < 2; ++end) {
    const auto centre = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back({0, 0, end * 30.0});
    for (int s = 0; s < 32; ++s) {
      const std::int32_t a = end * 10 * 32 + s, b = end * 10 * 32 + (s + 1) % 32;
      m.faces.push_back(end ? std::array<std::int32_t, 3>{a, b, centre} : std::array<std::int32_t, 3>{b, a, centre});
      m.face_groups.push_back(2 + end);
    }
  }
  SurfaceModelParams p;
  p.grid_spacing_mm = 0.5;
  const SurfaceModelResult r = surface_model_distance(m, p);
  EXPECT_EQ(r.report.boundary_loops, 0);
  EXPECT_EQ(r.report.cap_groups, 2);
  EXPECT_EQ(r.report.mesh.cap_faces, 64);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_NEAR(r.grid.distance(Vector3d(0, 0, 15)), -4.98, 0.02);  // the 32-gon's inradius: 4.976
}
