// CGAL clean-up and remeshing of a capped duct surface: still closed, 2-manifold, outward, one
// piece; the target edge length reached; the vertices still on the analytic wall; the caps still
// flagged and still where the duct leaves the volume; an inward mesh turned outward.
#include <gtest/gtest.h>

#include "devoxelise_test_support.hpp"
#include "stages/devoxelise/devoxelise.hpp"

using namespace endoproto;
using namespace devox_test;

namespace {

struct Tube {
  ImageGeometry g = make_geometry(24, 24, 30, Vector3d(0.5, 0.5, 0.5));
  Vector3d c{5.8, 6.1, 7.0};
  Vector3d a = Vector3d(0.2, 0.1, 1.0).normalized();
  double r = 3.0;
  double sdf(const Vector3d& p) const { return tube_sdf(p, c, a, r); }
};

DevoxeliseResult devoxelise_tube(const Tube& t, bool cleanup, double remesh) {
  Intensity in;
  in.level_set = true;
  DevoxeliseParams p;
  p.iso = 0.0;
  p.inside = InsideSide::Below;
  p.cleanup = cleanup;
  p.cleanup_options.remesh_edge_mm = remesh;
  p.threads = 2;
  return devoxelise(make_phantom(t.g, [&t](const Vector3d& x) { return t.sdf(x); }, in), p);
}

}  // namespace

TEST(DevoxeliseCleanup, RemeshingKeepsAClosedOrientedDuctWithItsCaps) {
  const Tube t;
  const DevoxeliseResult plain = devoxelise_tube(t, false, 0.0);
  const DevoxeliseResult r = devoxelise_tube(t, true, 0.6);
  const MeshMeasures& m = r.report.mesh;
  ASSERT_TRUE(r.report.cleanup.has_value());
  EXPECT_TRUE(r.report.cleanup->remeshed);
  EXPECT_FALSE(r.report.cleanup->reoriented);
  EXPECT_TRUE(m.closed_manifold());
  EXPECT_EQ(m.components, 1);
  EXPECT_EQ(m.euler_characteristic, 2);
  EXPECT_GT(m.cap_faces, 0);
  // The enclosed volume is the marching-cubes surface's within 1 % (remeshing reprojects onto it).
  EXPECT_NEAR(m.enclosed_volume_mm3, plain.report.mesh.enclosed_volume_mm3, 0.01 * plain.report.mesh.enclosed_volume_mm3);

  // Mean edge length near the 0.6 mm target (CGAL splits above 4/3 and collapses below 4/5).
  double sum = 0.0;
  std::int64_t n = 0;
  for (const auto& f : r.mesh.faces)
    for (int k = 0; k < 3; ++k) {
      sum += (r.mesh.vertices[static_cast<size_t>(f[k])] - r.mesh.vertices[static_cast<size_t>(f[(k + 1) % 3])]).norm();
      ++n;
    }
  EXPECT_NEAR(sum / n, 0.6, 0.15);

  // Wall vertices (of wall faces only, away from the caps) on the analytic tube within 0.05 mm;
  // cap faces within half a voxel of the scan's boundary box.
  const ImageGeometry& g = t.g;
  double worst_wall = 0.0, worst_cap = 0.0;
  for (size_t f = 0; f < r.mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Vector3d& x = r.mesh.vertices[static_cast<size_t>(r.mesh.faces[f][k])];
      const Vector3d u = g.index_from_world(x);
      double to_box = std::numeric_limits<double>::infinity();
      for (int ax = 0; ax < 3; ++ax)
        to_box = std::min({to_box, (u[ax] + 0.5) * 0.5, (g.size[static_cast<size_t>(ax)] - 0.5 - u[ax]) * 0.5});
      if (r.mesh.face_labels[f] == 1) worst_cap = std::max(worst_cap, std::abs(to_box));
      else if (to_box > 1.0) worst_wall = std::max(worst_wall, std::abs(t.sdf(x)));
    }
  EXPECT_LE(worst_wall, 0.05);
  EXPECT_LE(worst_cap, 0.25 + 1e-9);
}

TEST(DevoxeliseCleanup, TurnsAnInwardMeshOutward) {
  const Tube t;
  DevoxeliseResult r = devoxelise_tube(t, false, 0.0);
  SurfaceMesh inward = r.mesh;
  for (auto& f : inward.faces) std::swap(f[1], f[2]);
  ASSERT_LT(measure_mesh(inward).enclosed_volume_mm3, 0.0);
  MeshCleanupOptions o;
  const MeshCleanupReport rep = cleanup_mesh(inward, o);
  EXPECT_TRUE(rep.reoriented);
  EXPECT_NEAR(measure_mesh(inward).enclosed_volume_mm3, r.report.mesh.enclosed_volume_mm3, 1e-6);
  EXPECT_EQ(rep.faces_after, rep.faces_before);  // nothing degenerate to remove
}
