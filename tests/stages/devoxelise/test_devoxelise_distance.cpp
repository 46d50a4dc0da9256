// Distance kernels against brute force: the separable EDT against all-pairs distances
// (anisotropic spacing), the band propagation against a plane's exact distance, Embree's
// closest points against a loop over all triangles, and the band's signs against the winding
// number.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "devoxelise_test_support.hpp"
#include "stages/devoxelise/isosurface.hpp"
#include "stages/devoxelise/narrow_band.hpp"
#include "stages/devoxelise/signed_distance.hpp"

using namespace endoproto;
using namespace devox_test;

namespace {

// A sphere's iso-surface from its level set (the mesh these tests query).
SurfaceMesh sphere_mesh(const ImageGeometry& g, const Vector3d& c, double r, PaddedMask* mask_out = nullptr) {
  PaddedMask mask;
  mask.size = {g.size[0] + 2, g.size[1] + 2, g.size[2] + 2};
  mask.inside.assign(static_cast<size_t>(mask.size[0] * mask.size[1] * mask.size[2]), 0);
  std::vector<float> phi(static_cast<size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const double d = sphere_sdf(g.world_from_index(Vector3d(double(i), double(j), double(k))), c, r);
        phi[static_cast<size_t>(g.linear_index(i, j, k))] = static_cast<float>(d);
        mask.inside[static_cast<size_t>(mask.index(i + 1, j + 1, k + 1))] = d < 0.0;
      }
  SurfaceMesh m = extract_isosurface(phi, g, mask, 2);
  if (mask_out) *mask_out = std::move(mask);
  return m;
}

}  // namespace

TEST(DevoxeliseDistance, SeparableEdtEqualsBruteForceWithAnisotropicSpacing) {
  const ImageGeometry g = make_geometry(13, 11, 9, Vector3d(0.5, 0.7, 1.1), Vector3d(1, 2, 3));
  std::mt19937_64 rng(1);
  for (double density : {0.02, 0.1, 0.5, 0.9}) {
    std::bernoulli_distribution bit(density);
    std::vector<std::uint8_t> in(static_cast<size_t>(g.voxel_count()));
    for (auto& b : in) b = bit(rng);
    const std::vector<float> d = signed_edt(in, g, 3);
    double worst = 0.0;
    for (std::int64_t k = 0; k < 9; ++k)
      for (std::int64_t j = 0; j < 11; ++j)
        for (std::int64_t i = 0; i < 13; ++i) {
          const auto n = static_cast<size_t>(g.linear_index(i, j, k));
          double best = std::numeric_limits<double>::infinity();
          for (std::int64_t kk = 0; kk < 9; ++kk)
            for (std::int64_t jj = 0; jj < 11; ++jj)
              for (std::int64_t ii = 0; ii < 13; ++ii)
                if (in[static_cast<size_t>(g.linear_index(ii, jj, kk))] != in[n])
                  best = std::min(best, std::sqrt(std::pow((ii - i) * 0.5, 2) + std::pow((jj - j) * 0.7, 2) +
                                                  std::pow((kk - k) * 1.1, 2)));
          if (!std::isfinite(best)) continue;  // a mask of one class only
          worst = std::max(worst, std::abs((in[n] ? -best : best) - d[n]));
        }
    // float32 output of distances up to ~13 mm.
    EXPECT_LT(worst, 1e-5) << "density " << density;
  }
}

namespace {

// Worst error of the propagated distance of the plane n . x = offset from exact band values
// and closest points within `band_mm`, over the points whose foot on the plane lies inside the
// grid (the band beyond the grid is missing, as the mesh beyond a grid is in devoxelise).
double plane_propagation_error(const ImageGeometry& g, const Vector3d& n, double offset, double band_mm) {
  std::vector<std::uint8_t> cls(static_cast<size_t>(g.voxel_count()));
  BandPoints band;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const Vector3d x = g.world_from_index(Vector3d(double(i), double(j), double(k)));
        const double d = n.dot(x) - offset;
        const auto at = g.linear_index(i, j, k);
        cls[static_cast<size_t>(at)] = d < 0.0 ? kGridInside : 0;
        if (std::abs(d) <= band_mm) {
          cls[static_cast<size_t>(at)] |= kGridExact;
          band.index.push_back(at);
          band.distance_mm.push_back(static_cast<float>(d));
          band.closest_mm.push_back((x - d * n).cast<float>());
        }
      }
  std::vector<float> out;
  propagate_signed_distance(g, cls, band, out, 2);
  double worst = 0.0;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const Vector3d x = g.world_from_index(Vector3d(double(i), double(j), double(k)));
        const double d = n.dot(x) - offset;
        const Vector3d foot = g.index_from_world(x - d * n);
        bool in_grid = true;
        for (int a = 0; a < 3; ++a) in_grid = in_grid && foot[a] >= 1.0 && foot[a] <= g.size[static_cast<size_t>(a)] - 2.0;
        if (!in_grid) continue;
        worst = std::max(worst, std::abs(out[static_cast<size_t>(g.linear_index(i, j, k))] - d));
      }
  return worst;
}

}  // namespace

TEST(DevoxeliseDistance, BandPropagationIsExactForAGridPlaneAndCloseForAnObliqueOne) {
  const ImageGeometry g = make_geometry(21, 17, 15, Vector3d(0.5, 0.6, 0.7));
  // Plane normal to k: every point's nearest band point lies on its normal, so the propagated
  // value is exact (float32).
  EXPECT_LT(plane_propagation_error(g, Vector3d(0, 0, 1), 4.33, 1.2), 1e-5);
  // Oblique plane: the nearest band point on the lattice may sit beside the point's normal;
  // |p - q| + |d(q)| then errs by l^2 / 2|p - q| for a lateral offset l. Stated bound: a quarter
  // of the coarsest spacing (0.175 mm here), against half a voxel and more for a binary EDT.
  const double oblique = plane_propagation_error(g, Vector3d(0.3, 0.8, 0.52).normalized(), 4.3, 1.2);
  std::printf("oblique plane: worst propagated error %.4f mm\n", oblique);
  EXPECT_LT(oblique, 0.25 * 0.7);
}

TEST(DevoxeliseDistance, EmbreeClosestPointsEqualBruteForceAndSignsTheWindingNumber) {
  const ImageGeometry g = make_geometry(16, 16, 16, Vector3d(0.5, 0.5, 0.5));
  const Vector3d c(3.73, 3.81, 3.66);
  const SurfaceMesh mesh = sphere_mesh(g, c, 2.6);
  const MeshDistance md(mesh, 2);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 9.0);
  for (int n = 0; n < 300; ++n) {
    const Vector3d p(u(rng), u(rng), u(rng));
    const MeshDistance::Closest q = md.closest(p);
    ASSERT_TRUE(q.found);
    EXPECT_NEAR(q.distance_mm, brute_mesh_distance(mesh, p), 1e-9);
    EXPECT_NEAR((q.point - p).norm(), q.distance_mm, 1e-9);
    EXPECT_EQ(q.sign, winding_number(mesh, p) > 0.5 ? -1 : 1);
    // With a radius below the distance nothing is found.
    EXPECT_FALSE(md.closest(p, 0.9 * q.distance_mm).found);
  }
}

TEST(DevoxeliseDistance, BandHoldsEveryPointWithinItsWidthWithExactSignedValues) {
  const ImageGeometry g = make_geometry(16, 16, 16, Vector3d(0.5, 0.5, 0.5));
  const Vector3d c(3.73, 3.81, 3.66);
  PaddedMask mask;
  const SurfaceMesh mesh = sphere_mesh(g, c, 2.6, &mask);
  const MeshDistance md(mesh, 2);
  // The padded scan grid, as devoxelise uses it.
  ImageGeometry G = g;
  G.size = mask.size;
  G.origin_mm = g.origin_mm - g.spacing_mm;
  for (const bool from_mask : {true, false}) {
    std::vector<std::uint8_t> cls = mask.inside;
    BandPoints band;
    BandOptions o;
    o.band_mm = 1.0;
    o.sign_from_mask = from_mask;
    const BandStats st = correct_narrow_band(md, mesh, G, cls, band, o);
    EXPECT_EQ(st.sign_disagreements, 0);
    std::int64_t within = 0;
    size_t b = 0;
    for (std::int64_t n = 0; n < G.voxel_count(); ++n) {
      const Vector3d x = G.world_from_index(Vector3d(double(n % G.size[0]), double((n / G.size[0]) % G.size[1]),
                                                     double(n / (G.size[0] * G.size[1]))));
      const double d = brute_mesh_distance(mesh, x);
      const bool exact = (cls[static_cast<size_t>(n)] & kGridExact) != 0;
      EXPECT_EQ(exact, d <= 1.0) << n;
      if (!exact) continue;
      ++within;
      ASSERT_EQ(band.index[b], n);
      const double sign = winding_number(mesh, x) > 0.5 ? -1.0 : 1.0;
      EXPECT_NEAR(band.distance_mm[b], sign * d, 1e-5);
      ++b;
    }
    EXPECT_EQ(st.exact_points, within);
    EXPECT_GT(within, 500);
  }
}

TEST(DevoxeliseDistance, GridCoversTheScanPlusOneVoxel) {
  const ImageGeometry scan = make_geometry(10, 20, 7, Vector3d(0.5, 0.6, 1.5), Vector3d(-4, 2, 9));
  const ImageGeometry same = distance_grid_geometry(scan, std::nullopt);
  EXPECT_EQ(same.size, (std::array<std::int64_t, 3>{12, 22, 9}));
  EXPECT_TRUE(same.origin_mm.isApprox(Vector3d(-4.5, 1.4, 7.5)));
  const ImageGeometry fine = distance_grid_geometry(scan, 0.4);
  // Extents (n + 1) h: 5.5, 12.6, 12 mm -> ceil(extent / 0.4) + 1 points.
  EXPECT_EQ(fine.size, (std::array<std::int64_t, 3>{15, 33, 31}));
  Vector3d lo, hi, flo, fhi;
  same.world_bounds(lo, hi);
  fine.world_bounds(flo, fhi);
  EXPECT_TRUE((flo - lo).cwiseAbs().maxCoeff() < 1e-12);
  EXPECT_TRUE((fhi - hi).minCoeff() >= -1e-12);
}
