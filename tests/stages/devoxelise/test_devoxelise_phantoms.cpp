// Accuracy of the whole stage on analytic phantoms (spheres, straight and curved tubes,
// ellipsoids; erfc partial-volume intensities and level sets; 0.5 mm and anisotropic spacing).
// Truths: the shapes' exact signed distances (devoxelise_test_support.hpp), and, for grid
// queries, the exact distance to our own mesh by brute force over all its triangles.
// Tolerances (the issue's): wall vertices within 0.05 mm RMS and 0.15 mm max of the analytic
// surface; grid within 0.05 mm of the analytic signed distance inside the band and half a voxel
// beyond; trilinear grid queries within 0.05 mm of the exact mesh distance within 2 voxels of
// the wall. Anisotropic and noisy cases state their own, looser, bounds.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "devoxelise_test_support.hpp"
#include "stages/devoxelise/devoxelise.hpp"

using namespace endoproto;
using namespace devox_test;

namespace {

struct Case {
  const char* name;
  ImageGeometry g;
  Sdf sdf;
  Intensity intensity;
  std::optional<double> grid_spacing = std::nullopt;
  double vertex_rms_mm = 0.05, vertex_max_mm = 0.15;
  double band_tol_mm = 0.05;
  double beyond_tol_voxels = 0.5;
  bool caps = false;  // the shape leaves the volume
};

struct Outcome {
  DevoxeliseResult r;
  ErrorStats vertex, band, beyond, query;
};

// Distance from a world point to the scan's boundary box (voxel centres +- half a voxel), where
// the caps close the duct: comparisons with an infinite tube are fair only farther from it
// than from the wall.
double distance_to_box(const ImageGeometry& g, const Vector3d& p) {
  const Vector3d u = g.index_from_world(p);
  double d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double lo = (u[a] + 0.5) * g.spacing_mm[a];
    const double hi = (g.size[static_cast<size_t>(a)] - 0.5 - u[a]) * g.spacing_mm[a];
    d = std::min({d, lo, hi});
  }
  return d;
}

Outcome run(const Case& c) {
  const Volume v = make_phantom(c.g, c.sdf, c.intensity);
  DevoxeliseParams p;
  p.iso = c.intensity.iso();
  p.inside = c.intensity.level_set ? InsideSide::Below : InsideSide::Above;
  p.grid_spacing_mm = c.grid_spacing;
  p.threads = 2;
  p.where = c.name;
  Outcome o{devoxelise(v, p), {}, {}, {}, {}};
  const DevoxeliseResult& r = o.r;

  std::vector<double> e;
  for (const auto& x : wall_vertices(r.mesh)) e.push_back(c.sdf(x));
  o.vertex = error_stats(e);

  const ImageGeometry& G = r.grid.geometry;
  const double voxel = G.spacing_mm.maxCoeff();
  std::vector<double> eb, ef;
  for (std::int64_t k = 0; k < G.size[2]; ++k)
    for (std::int64_t j = 0; j < G.size[1]; ++j)
      for (std::int64_t i = 0; i < G.size[0]; ++i) {
        const Vector3d x = G.world_from_index(Vector3d(double(i), double(j), double(k)));
        const double truth = c.sdf(x);
        if (c.caps && distance_to_box(c.g, x) < std::abs(truth) + 2.0 * voxel) continue;
        const double got = r.grid.distance_mm[static_cast<size_t>(G.linear_index(i, j, k))];
        // Inside the band, minus the wall's own error, so the two sets do not overlap.
        if (std::abs(truth) <= r.report.band_mm - 0.2) eb.push_back(got - truth);
        else if (std::abs(truth) > r.report.band_mm + 0.2) ef.push_back((got - truth) / voxel);
      }
  o.band = error_stats(eb);
  o.beyond = error_stats(ef);

  // Random points within 2 grid voxels of the wall: off random wall vertices along random
  // directions; truth = exact signed distance to the mesh (brute force, sign of the winding).
  std::mt19937_64 rng(42);
  const std::vector<Vector3d> wall = wall_vertices(r.mesh);
  std::uniform_int_distribution<size_t> pick(0, wall.size() - 1);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> len(0.0, 2.0 * voxel);
  std::vector<double> eq;
  while (eq.size() < 150) {
    Vector3d dir(gauss(rng), gauss(rng), gauss(rng));
    const Vector3d x = wall[pick(rng)] + len(rng) * dir.normalized();
    const double unsigned_d = brute_mesh_distance(r.mesh, x);
    if (unsigned_d > 2.0 * voxel) continue;
    if (c.caps && distance_to_box(c.g, x) < 3.0 * voxel) continue;
    const double truth = winding_number(r.mesh, x) > 0.5 ? -unsigned_d : unsigned_d;
    eq.push_back(r.grid.distance(x) - truth);
  }
  o.query = error_stats(eq);
  std::printf("%-28s vertices rms %.4f max %.4f mm | band max %.4f mm | beyond max %.3f voxel | query max %.4f mm\n",
              c.name, o.vertex.rms, o.vertex.max, o.band.max, o.beyond.max, o.query.max);
  return o;
}

void expect_accuracy(const Case& c, const Outcome& o) {
  const MeshMeasures& m = o.r.report.mesh;
  EXPECT_TRUE(m.closed_manifold());
  EXPECT_EQ(m.components, 1);
  EXPECT_EQ(o.r.report.band.sign_disagreements, 0);
  EXPECT_LE(o.vertex.rms, c.vertex_rms_mm);
  EXPECT_LE(o.vertex.max, c.vertex_max_mm);
  EXPECT_GT(o.band.n, 100);
  EXPECT_LE(o.band.max, c.band_tol_mm);
  EXPECT_GT(o.beyond.n, 50);
  EXPECT_LE(o.beyond.max, c.beyond_tol_voxels);
  EXPECT_LE(o.query.max, 0.05);
  if (c.caps) {
    EXPECT_GT(m.cap_faces, 0);
  } else {
    EXPECT_EQ(m.cap_faces, 0);
  }
}

const Vector3d h05(0.5, 0.5, 0.5);

}  // namespace

TEST(DevoxelisePhantoms, SphereErfcEdge) {
  const ImageGeometry g = make_geometry(26, 26, 26, h05);
  const Vector3d c(6.27, 6.11, 6.38);
  Case k{"sphere erfc 0.5 mm", g, [c](const Vector3d& p) { return sphere_sdf(p, c, 4.0); }, Intensity{}};
  const Outcome o = run(k);
  expect_accuracy(k, o);
  // Genus 0, and the volume enclosed: 4/3 pi r^3 within 1 %.
  EXPECT_EQ(o.r.report.mesh.euler_characteristic, 2);
  EXPECT_NEAR(o.r.report.mesh.enclosed_volume_mm3, 4.0 / 3.0 * M_PI * 64.0, 0.01 * 268.1);
}

TEST(DevoxelisePhantoms, SphereLevelSetOnAResampledGrid) {
  const ImageGeometry g = make_geometry(26, 26, 26, h05, Vector3d(-3, 4, 10));
  const Vector3d c = g.world_from_index(Vector3d(12.37, 12.71, 12.13));
  Intensity in;
  in.level_set = true;
  Case k{"sphere level set, grid 0.3", g, [c](const Vector3d& p) { return sphere_sdf(p, c, 4.5); }, in, 0.3};
  const Outcome o = run(k);
  expect_accuracy(k, o);
  EXPECT_FALSE(o.r.report.grid_is_scan_grid);
  EXPECT_NEAR(o.r.grid.geometry.spacing_mm.x(), 0.3, 1e-12);
}

TEST(DevoxelisePhantoms, StraightObliqueTubeLeavingTheVolume) {
  const ImageGeometry g = make_geometry(30, 28, 40, h05);
  const Vector3d c(7.1, 6.9, 10.0), a = Vector3d(0.25, -0.2, 1.0).normalized();
  Case k{"oblique tube erfc", g, [c, a](const Vector3d& p) { return tube_sdf(p, c, a, 3.0); }, Intensity{}};
  k.caps = true;
  const Outcome o = run(k);
  expect_accuracy(k, o);
  // A tube through two faces: a sphere topologically, closed by two caps.
  EXPECT_EQ(o.r.report.mesh.euler_characteristic, 2);
}

TEST(DevoxelisePhantoms, CurvedTubeTorusArc) {
  const ImageGeometry g = make_geometry(40, 30, 26, h05);
  // A torus of major radius 12 mm centred outside the volume: one arc of it crosses the volume.
  const Vector3d c(10.0, -6.0, 6.3), n(0.0, 0.0, 1.0);
  Case k{"curved tube erfc", g, [c, n](const Vector3d& p) { return torus_sdf(p, c, n, 12.0, 3.0); }, Intensity{}};
  k.caps = true;
  expect_accuracy(k, run(k));
}

TEST(DevoxelisePhantoms, RotatedEllipsoidLevelSet) {
  // A rotated, mirrored scan (det = -1): distances and orientation must not care.
  Eigen::Matrix3d dir = Eigen::AngleAxisd(0.4, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  dir.col(2) = -dir.col(2);
  const ImageGeometry g = make_geometry(28, 24, 24, h05, Vector3d(20, -5, 3), dir);
  const Vector3d c = g.world_from_index(Vector3d(13.41, 11.73, 11.62));
  const Vector3d e(5.0, 3.6, 3.0);
  Intensity in;
  in.level_set = true;
  Case k{"ellipsoid level set rotated", g, [c, e](const Vector3d& p) { return ellipsoid_sdf(p, c, e); }, in};
  const Outcome o = run(k);
  expect_accuracy(k, o);
  // The inscribed polyhedron with vertices linearly interpolated on a curved level set lies
  // slightly inside it (about 0.015 mm here): volume within 2 %.
  EXPECT_NEAR(o.r.report.mesh.enclosed_volume_mm3, 4.0 / 3.0 * M_PI * e.prod(), 0.02 * 4.0 / 3.0 * M_PI * e.prod());
}

TEST(DevoxelisePhantoms, AnisotropicTubeErfc) {
  // 0.5 x 0.5 x 0.8 mm voxels, the wall's partial volume set by the coarse axis: the errors scale
  // with the coarsest spacing (stated bounds 0.08 mm RMS, 0.24 mm max, the 0.5 mm ones x 1.6).
  const ImageGeometry g = make_geometry(30, 30, 26, Vector3d(0.5, 0.5, 0.8));
  const Vector3d c(7.3, 7.1, 10.0), a = Vector3d(0.6, 0.3, 1.0).normalized();
  Intensity in;
  in.sigma_pv_mm = 0.4;
  Case k{"anisotropic tube erfc", g, [c, a](const Vector3d& p) { return tube_sdf(p, c, a, 3.2); }, in};
  k.caps = true;
  k.vertex_rms_mm = 0.08;
  k.vertex_max_mm = 0.24;
  k.band_tol_mm = 0.08;
  expect_accuracy(k, run(k));
}

TEST(DevoxelisePhantoms, NoisySphereDegradesGracefully) {
  // Gaussian noise of 5 % and 10 % of the contrast, with 0.5 mm pre-smoothing. Smoothing a
  // curved wall moves its half-way level inwards by about sigma^2 / R (0.08 mm here), and noise
  // adds jitter: stated bounds, growing with the noise, 0.12 / 0.15 mm RMS and 0.4 / 0.5 mm max.
  const ImageGeometry g = make_geometry(28, 28, 28, h05);
  const Vector3d c(6.77, 7.01, 6.88);
  const double bound_rms[2] = {0.12, 0.15}, bound_max[2] = {0.4, 0.5};
  double previous_rms = 0.0;
  for (int level = 0; level < 2; ++level) {
    Intensity in;
    in.noise_sigma = (level == 0 ? 0.05 : 0.10) * (in.fg - in.bg);
    in.seed = 9;
    const Volume v = make_phantom(g, [c](const Vector3d& p) { return sphere_sdf(p, c, 4.5); }, in);
    DevoxeliseParams p;
    p.iso = in.iso();
    p.smooth_sigma_mm = 0.5;
    p.seed_mm = c;
    p.threads = 2;
    const DevoxeliseResult r = devoxelise(v, p);
    std::vector<double> e;
    for (const auto& x : wall_vertices(r.mesh)) e.push_back(sphere_sdf(x, c, 4.5));
    const ErrorStats s = error_stats(e);
    std::printf("noise %2.0f %% + smoothing 0.5 mm: vertices rms %.4f max %.4f mm, components %lld\n",
                level == 0 ? 5.0 : 10.0, s.rms, s.max, static_cast<long long>(r.report.mesh.components));
    EXPECT_TRUE(r.report.mesh.closed_manifold());
    EXPECT_EQ(r.report.mesh.components, 1);
    EXPECT_LE(s.rms, bound_rms[level]);
    EXPECT_LE(s.max, bound_max[level]);
    EXPECT_GE(s.rms, previous_rms * 0.9);
    previous_rms = s.rms;
  }
}

TEST(DevoxelisePhantoms, SameOutputsForAnyThreadCount) {
  // Every parallel step writes to places fixed by the index: mesh, mask and grid are identical
  // bit for bit whatever the thread count.
  const ImageGeometry g = make_geometry(30, 28, 40, h05);
  const Vector3d c(7.1, 6.9, 10.0), a = Vector3d(0.25, -0.2, 1.0).normalized();
  Intensity in;
  in.noise_sigma = 20.0;
  const Volume v = make_phantom(g, [c, a](const Vector3d& p) { return tube_sdf(p, c, a, 3.0); }, in);
  DevoxeliseParams p;
  p.iso = in.iso();
  p.smooth_sigma_mm = 0.4;
  p.threads = 1;
  const DevoxeliseResult one = devoxelise(v, p);
  for (int threads : {2, 5}) {
    p.threads = threads;
    const DevoxeliseResult many = devoxelise(v, p);
    EXPECT_TRUE(one.mesh.vertices == many.mesh.vertices);
    EXPECT_TRUE(one.mesh.faces == many.mesh.faces);
    EXPECT_TRUE(one.mesh.face_labels == many.mesh.face_labels);
    EXPECT_TRUE(one.mask.as<std::uint8_t>() == many.mask.as<std::uint8_t>());
    EXPECT_TRUE(one.grid.distance_mm == many.grid.distance_mm);
  }
}
