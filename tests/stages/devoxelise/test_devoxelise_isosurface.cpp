// Topology of the iso-surface, checked against independent truths: the mesh measures of
// hand-made meshes (analytic area, volume, Euler characteristic) and, for every cube
// configuration and for random masks, the generalised winding number (solid angles), which must
// be 1 at every lumen voxel centre and 0 at every other one if the mesh separates them.
#include <gtest/gtest.h>

#include <random>

#include "devoxelise_test_support.hpp"
#include "stages/devoxelise/isosurface.hpp"
#include "stages/devoxelise/mesh_measures.hpp"

using namespace endoproto;
using namespace devox_test;

namespace {

// A mask and signed field on a scan of size n from a 0/1 pattern, phi in [-1, -0.05] inside and
// [0, 1] outside (zero included: an outside value of exactly 0 must still give a valid mesh).
struct MaskedField {
  ImageGeometry g;
  PaddedMask mask;
  std::vector<float> phi;
};

MaskedField masked_field(const ImageGeometry& g, const std::vector<std::uint8_t>& inside, std::uint64_t seed) {
  MaskedField m;
  m.g = g;
  m.mask.size = {g.size[0] + 2, g.size[1] + 2, g.size[2] + 2};
  m.mask.inside.assign(static_cast<size_t>(m.mask.size[0] * m.mask.size[1] * m.mask.size[2]), 0);
  m.phi.resize(inside.size());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const auto n = static_cast<size_t>(g.linear_index(i, j, k));
        m.mask.inside[static_cast<size_t>(m.mask.index(i + 1, j + 1, k + 1))] = inside[n];
        const double r = u(rng);
        m.phi[n] = static_cast<float>(inside[n] ? -0.05 - 0.95 * r : (r < 0.1 ? 0.0 : r));
      }
  return m;
}

// Winding number at every voxel centre against the mask; returns the number of mismatches.
int winding_mismatches(const SurfaceMesh& mesh, const ImageGeometry& g, const std::vector<std::uint8_t>& inside) {
  int bad = 0;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const double w = winding_number(mesh, g.world_from_index(Vector3d(double(i), double(j), double(k))));
        const double expect = inside[static_cast<size_t>(g.linear_index(i, j, k))] ? 1.0 : 0.0;
        if (std::abs(w - expect) > 1e-6) ++bad;
      }
  return bad;
}

SurfaceMesh unit_cube() {
  SurfaceMesh m;
  for (int c = 0; c < 8; ++c) m.vertices.emplace_back(c & 1, (c >> 1) & 1, (c >> 2) & 1);
  // Two triangles per face, counter-clockwise seen from outside.
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : q) {
    m.faces.push_back({f[0], f[1], f[2]});
    m.faces.push_back({f[0], f[2], f[3]});
  }
  return m;
}

}  // namespace

TEST(DevoxeliseMeshMeasures, UnitCubeIsAClosedGenusZeroSolid) {
  const MeshMeasures m = measure_mesh(unit_cube());
  // Truth: area 6, volume 1, V - E + F = 8 - 18 + 12 = 2.
  EXPECT_NEAR(m.area_mm2, 6.0, 1e-12);
  EXPECT_NEAR(m.enclosed_volume_mm3, 1.0, 1e-12);
  EXPECT_EQ(m.euler_characteristic, 2);
  EXPECT_EQ(m.components, 1);
  EXPECT_EQ(m.genus(), 0);
  EXPECT_TRUE(m.closed_manifold());
}

TEST(DevoxeliseMeshMeasures, DetectsHolesFlipsDegeneraciesAndFans) {
  SurfaceMesh open = unit_cube();
  open.faces.pop_back();
  EXPECT_EQ(measure_mesh(open).boundary_edges, 3);
  EXPECT_FALSE(measure_mesh(open).closed_manifold());

  SurfaceMesh flipped = unit_cube();
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  EXPECT_EQ(measure_mesh(flipped).misoriented_edges, 3);

  SurfaceMesh degenerate = unit_cube();
  degenerate.vertices.push_back(Vector3d(0.5, 0.0, 0.0));
  degenerate.faces.push_back({0, 1, 8});  // collinear: zero area
  EXPECT_EQ(measure_mesh(degenerate).degenerate_faces, 1);

  // Two cubes sharing one vertex: every edge has two faces, but the shared vertex has two fans.
  SurfaceMesh pinched = unit_cube();
  const SurfaceMesh other = unit_cube();
  const auto base = static_cast<std::int32_t>(pinched.vertices.size());
  for (const auto& v : other.vertices) pinched.vertices.push_back(v + Vector3d(1, 1, 1));
  for (auto f : other.faces) {
    for (auto& x : f) x = (x == 0) ? 7 : x + base;
    pinched.faces.push_back(f);
  }
  const MeshMeasures pm = measure_mesh(pinched);
  EXPECT_EQ(pm.boundary_edges, 0);
  EXPECT_EQ(pm.nonmanifold_vertices, 1);
  EXPECT_EQ(pm.unreferenced_vertices, 1);
}

TEST(DevoxeliseIsosurface, EveryCubeConfigurationGivesOneClosedOrientedSurface) {
  const ImageGeometry g = make_geometry(2, 2, 2, Vector3d(1.0, 1.0, 1.0));
  for (int config = 1; config < 256; ++config) {
    std::vector<std::uint8_t> inside(8);
    for (int c = 0; c < 8; ++c) inside[static_cast<size_t>(g.linear_index(c & 1, (c >> 1) & 1, (c >> 2) & 1))] = (config >> c) & 1;
    const MaskedField f = masked_field(g, inside, static_cast<std::uint64_t>(config));
    const SurfaceMesh mesh = extract_isosurface(f.phi, g, f.mask, 1);
    const MeshMeasures m = measure_mesh(mesh);
    SCOPED_TRACE("configuration " + std::to_string(config));
    ASSERT_TRUE(m.closed_manifold());
    // All corners of a cube are 26-adjacent: one lumen, one surface, a sphere (chi = 2).
    EXPECT_EQ(m.components, 1);
    EXPECT_EQ(m.euler_characteristic, 2);
    EXPECT_GT(m.enclosed_volume_mm3, 0.0);
    EXPECT_EQ(winding_mismatches(mesh, g, inside), 0);
  }
}

TEST(DevoxeliseIsosurface, RandomMasksAreSeparatedByAClosedManifold) {
  const ImageGeometry g = make_geometry(6, 5, 7, Vector3d(0.5, 0.7, 1.1));
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const double density = 0.2 + 0.6 * (trial % 5) / 4.0;
    std::bernoulli_distribution bit(density);
    std::vector<std::uint8_t> inside(static_cast<size_t>(g.voxel_count()));
    for (auto& b : inside) b = bit(rng);
    const MaskedField f = masked_field(g, inside, rng());
    const SurfaceMesh mesh = extract_isosurface(f.phi, g, f.mask, 2);
    if (std::count(inside.begin(), inside.end(), 1) == 0) {
      EXPECT_TRUE(mesh.empty());
      continue;
    }
    const MeshMeasures m = measure_mesh(mesh);
    SCOPED_TRACE("trial " + std::to_string(trial));
    ASSERT_TRUE(m.closed_manifold());
    EXPECT_EQ(winding_mismatches(mesh, g, inside), 0);
  }
}

TEST(DevoxeliseIsosurface, SameMeshForAnyThreadCount) {
  const ImageGeometry g = make_geometry(23, 19, 31, Vector3d(0.5, 0.5, 0.5));
  std::mt19937_64 rng(3);
  std::bernoulli_distribution bit(0.45);
  std::vector<std::uint8_t> inside(static_cast<size_t>(g.voxel_count()));
  for (auto& b : inside) b = bit(rng);
  const MaskedField f = masked_field(g, inside, 11);
  const SurfaceMesh one = extract_isosurface(f.phi, g, f.mask, 1);
  for (int threads : {2, 3, 7}) {
    const SurfaceMesh many = extract_isosurface(f.phi, g, f.mask, threads);
    ASSERT_EQ(one.vertices.size(), many.vertices.size());
    ASSERT_EQ(one.faces.size(), many.faces.size());
    EXPECT_TRUE(one.vertices == many.vertices);
    EXPECT_TRUE(one.faces == many.faces);
    EXPECT_TRUE(one.face_labels == many.face_labels);
  }
}

TEST(DevoxeliseIsosurface, OrientationSurvivesAMirroringDirectionMatrix) {
  // det(direction) = -1: index space is mirrored in the world, the winding must be flipped back.
  Eigen::Matrix3d mirror;
  mirror << 0, 1, 0, 1, 0, 0, 0, 0, 1;
  const ImageGeometry g = make_geometry(12, 12, 12, Vector3d(0.5, 0.6, 0.7), Vector3d(3, -2, 1), mirror);
  const Vector3d c = g.world_from_index(Vector3d(5.3, 5.6, 5.2));
  std::vector<std::uint8_t> inside(static_cast<size_t>(g.voxel_count()));
  MaskedField f;
  f.g = g;
  f.mask.size = {14, 14, 14};
  f.mask.inside.assign(14 * 14 * 14, 0);
  f.phi.resize(inside.size());
  for (std::int64_t k = 0; k < 12; ++k)
    for (std::int64_t j = 0; j < 12; ++j)
      for (std::int64_t i = 0; i < 12; ++i) {
        const double d = sphere_sdf(g.world_from_index(Vector3d(double(i), double(j), double(k))), c, 2.2);
        const auto n = static_cast<size_t>(g.linear_index(i, j, k));
        inside[n] = d < 0.0;
        f.phi[n] = static_cast<float>(d);
        f.mask.inside[static_cast<size_t>(f.mask.index(i + 1, j + 1, k + 1))] = inside[n];
      }
  const SurfaceMesh mesh = extract_isosurface(f.phi, g, f.mask, 2);
  const MeshMeasures m = measure_mesh(mesh);
  ASSERT_TRUE(m.closed_manifold());
  // Truth: 4/3 pi r^3 = 44.6 mm^3; the polyhedron is inscribed up to linear interpolation.
  EXPECT_NEAR(m.enclosed_volume_mm3, 4.0 / 3.0 * M_PI * 2.2 * 2.2 * 2.2, 0.05 * 44.6);
  EXPECT_EQ(winding_mismatches(mesh, g, inside), 0);
}

TEST(DevoxeliseIsosurface, CapsAreTheFacesOfThePaddingLayer) {
  // A bar of lumen through the whole volume along i: it leaves through the two i faces, so the
  // caps are exactly there, at half a voxel beyond the first and last voxel centres.
  const ImageGeometry g = make_geometry(8, 6, 6, Vector3d(0.5, 0.5, 0.5));
  std::vector<std::uint8_t> inside(static_cast<size_t>(g.voxel_count()), 0);
  for (std::int64_t k = 2; k < 4; ++k)
    for (std::int64_t j = 2; j < 4; ++j)
      for (std::int64_t i = 0; i < 8; ++i) inside[static_cast<size_t>(g.linear_index(i, j, k))] = 1;
  const MaskedField f = masked_field(g, inside, 5);
  const SurfaceMesh mesh = extract_isosurface(f.phi, g, f.mask, 1);
  ASSERT_TRUE(measure_mesh(mesh).closed_manifold());
  int caps = 0;
  for (size_t t = 0; t < mesh.faces.size(); ++t) {
    if (mesh.face_labels[t] != 1) continue;
    ++caps;
    // Every cap face lies in a padding cell along i: between index -1 and 0 or 7 and 8.
    for (int c = 0; c < 3; ++c) {
      const double x = mesh.vertices[static_cast<size_t>(mesh.faces[t][c])].x() / 0.5;
      EXPECT_TRUE((x >= -1.0 && x <= 0.0) || (x >= 7.0 && x <= 8.0)) << x;
    }
  }
  EXPECT_GT(caps, 0);
  // The cap vertices on padding edges sit at the scan's boundary, half a voxel out (|phi|
  // mirrored into the padding).
  for (const auto& v : mesh.vertices) {
    const double x = v.x() / 0.5;
    if (x < 0.0) {
      EXPECT_NEAR(x, -0.5, 1e-12);
    }
    if (x > 7.0) {
      EXPECT_NEAR(x, 7.5, 1e-12);
    }
  }
}
