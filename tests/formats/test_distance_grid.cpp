// DistanceGrid sampling (trilinear and Catmull-Rom), validation and file round trips.
// Truths: analytic fields (sphere signed distance, linear fields), finite differences of the
// interpolant itself, and the real VMTK level set whose zero iso-surface is a shipped mesh.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "formats/distance_grid.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"

using namespace endoproto;
namespace fs = std::filesystem;

namespace {

constexpr double kRadius = 10.0;  // sphere radius, mm

Eigen::Matrix3d test_rotation() {
  return Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
}

// Anisotropic (0.5, 0.7, 0.9 mm), rotated grid centred on `centre`, covering +-half_extent mm
// along each of its axes.
ImageGeometry rotated_geometry(const Eigen::Vector3d& centre, double half_extent) {
  ImageGeometry g;
  g.spacing_mm = {0.5, 0.7, 0.9};
  g.direction = test_rotation();
  Eigen::Vector3d half_index;
  for (int a = 0; a < 3; ++a) {
    g.size[a] = 2 * static_cast<std::int64_t>(std::ceil(half_extent / g.spacing_mm[a])) + 1;
    half_index[a] = 0.5 * double(g.size[a] - 1);
  }
  g.origin_mm = centre - g.direction * g.spacing_mm.cwiseProduct(half_index);
  g.validate("test grid");
  return g;
}

const Eigen::Vector3d kCentre(3.0, -7.0, 12.5);

double sphere_sdf(const Eigen::Vector3d& p) { return (p - kCentre).norm() - kRadius; }

DistanceGrid sphere_grid() {
  DistanceGrid grid;
  grid.geometry = rotated_geometry(kCentre, 14.0);
  const auto& g = grid.geometry;
  grid.distance_mm.resize(static_cast<size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        grid.distance_mm[static_cast<size_t>(g.linear_index(i, j, k))] =
            static_cast<float>(sphere_sdf(g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)))));
  validate_distance_grid(grid, "sphere");
  return grid;
}

// phi(i, j, k) = c . (i, j, k) + b with dyadic coefficients, so every voxel value is exact in
// float32. In world coordinates phi(p) = gw . (p - origin) + b with gw = direction diag(1/s) c:
// an independent route to the truth.
const Eigen::Vector3d kIndexSlope(0.5, -0.25, 0.125);
constexpr double kOffset = 1.0;

DistanceGrid linear_grid(const ImageGeometry& g) {
  DistanceGrid grid;
  grid.geometry = g;
  grid.distance_mm.resize(static_cast<size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        grid.distance_mm[static_cast<size_t>(g.linear_index(i, j, k))] =
            static_cast<float>(kIndexSlope.dot(Eigen::Vector3d(double(i), double(j), double(k))) + kOffset);
  return grid;
}

Eigen::Vector3d linear_world_gradient(const ImageGeometry& g) {
  return g.direction * kIndexSlope.cwiseQuotient(g.spacing_mm);
}

// Random point at a continuous index drawn uniformly in [lo, hi] per axis.
Eigen::Vector3d random_point(std::mt19937& rng, const ImageGeometry& g, const Eigen::Vector3d& lo,
                             const Eigen::Vector3d& hi) {
  Eigen::Vector3d ijk;
  for (int a = 0; a < 3; ++a) ijk[a] = std::uniform_real_distribution<double>(lo[a], hi[a])(rng);
  return g.world_from_index(ijk);
}

Eigen::Vector3d index_max(const ImageGeometry& g) {
  return Eigen::Vector3d(double(g.size[0] - 1), double(g.size[1] - 1), double(g.size[2] - 1));
}

// Random point in the spherical shell kRadius - 2 <= r <= kRadius + 2 around kCentre.
Eigen::Vector3d random_shell_point(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
  const double r = std::uniform_real_distribution<double>(kRadius - 2.0, kRadius + 2.0)(rng);
  return kCentre + r * d.normalized();
}

Eigen::Vector3d central_difference(const DistanceGrid& grid, const Eigen::Vector3d& p,
                                   GridInterpolation interp, double h) {
  Eigen::Vector3d g;
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(a);
    g[a] = (grid.distance(p + e, interp) - grid.distance(p - e, interp)) / (2.0 * h);
  }
  return g;
}

// Distance of a continuous index from the nearest integer, per axis, minimised over axes.
double distance_to_cell_face(const ImageGeometry& g, const Eigen::Vector3d& p) {
  const Eigen::Vector3d u = g.index_from_world(p);
  double m = 1.0;
  for (int a = 0; a < 3; ++a) m = std::min(m, std::abs(u[a] - std::round(u[a])));
  return m;
}

// What validate_distance_grid says of `grid`: its error message, or "no error".
std::string validation_message(const DistanceGrid& grid, const std::string& where) {
  try {
    validate_distance_grid(grid, where);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

// Trilinear error bound for a C2 field: |f - I f| <= sum_a h_a^2 / 8 max |d2f/dx_a^2| over the
// cell (tensor product of 1D linear interpolation, whose operator norm is 1). For |p - c| - R
// the Hessian is (I - n n^T) / r, so every second directional derivative is <= 1 / r. With
// h = (0.5, 0.7, 0.9) mm, sum h^2 / 8 = 0.19375 mm^2; points with r >= 8 mm lie in cells whose
// corners have r >= 8 - |cell diagonal| = 8 - 1.245 mm, so the bound is 0.19375 / 6.755 =
// 0.0287 mm, plus 1e-5 mm for float32 storage of values below 30 mm.
TEST(DistanceGrid, TrilinearSphereErrorWithinCurvatureBound) {
  const DistanceGrid grid = sphere_grid();
  std::mt19937 rng(1);
  const double h2 = grid.geometry.spacing_mm.squaredNorm();
  const double bound = h2 / 8.0 / (kRadius - 2.0 - std::sqrt(h2)) + 1e-5;
  ASSERT_NEAR(bound, 0.0287, 1e-4);
  double max_error = 0.0;
  for (int n = 0; n < 20000; ++n) {
    const Eigen::Vector3d p = random_shell_point(rng);
    max_error = std::max(max_error, std::abs(grid.distance(p) - sphere_sdf(p)));
  }
  EXPECT_LT(max_error, bound);
  // The bound is not vacuous: the interpolant does differ from the sphere by a curvature term.
  EXPECT_GT(max_error, 0.1 * bound);
}

// Keys' cubic convolution is third-order accurate (error O(h^3 f''')), trilinear second-order:
// with h / r ~ 0.07 the cubic error must be an order smaller (observed: 60 times). Tolerance:
// max cubic error below a tenth of the max trilinear error over the same points.
TEST(DistanceGrid, CatmullRomSphereMoreAccurateThanTrilinear) {
  const DistanceGrid grid = sphere_grid();
  std::mt19937 rng(2);
  double max_lin = 0.0, max_cubic = 0.0;
  for (int n = 0; n < 20000; ++n) {
    const Eigen::Vector3d p = random_shell_point(rng);
    max_lin = std::max(max_lin, std::abs(grid.distance(p, GridInterpolation::Trilinear) - sphere_sdf(p)));
    max_cubic = std::max(max_cubic, std::abs(grid.distance(p, GridInterpolation::CatmullRom) - sphere_sdf(p)));
  }
  EXPECT_LT(max_cubic, 0.1 * max_lin) << "trilinear " << max_lin << " mm, Catmull-Rom " << max_cubic << " mm";
}

// Both interpolants reproduce a linear field, value and world gradient, everywhere inside the
// grid including the border cells (Catmull-Rom through its linearly extrapolated ghost samples).
// Truth: gw . (p - origin) + b; tolerance 1e-10 (double rounding on values below 40).
TEST(DistanceGrid, LinearFieldReproducedExactlyThroughRotation) {
  ImageGeometry g = rotated_geometry(Eigen::Vector3d(-4.0, 2.0, 1.0), 5.0);
  const DistanceGrid grid = linear_grid(g);
  validate_distance_grid(grid, "linear");
  const Eigen::Vector3d gw = linear_world_gradient(g);
  std::mt19937 rng(3);
  const Eigen::Vector3d hi = index_max(g);
  for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
    for (int n = 0; n < 2000; ++n) {
      // A third of the points within the first or last cell of some axis, where borders matter.
      Eigen::Vector3d lo_u = Eigen::Vector3d::Zero(), hi_u = hi;
      if (n % 3 == 0) hi_u[n % 9 / 3] = 1.0;
      if (n % 3 == 1) lo_u[n % 9 / 3] = hi[n % 9 / 3] - 1.0;
      const Eigen::Vector3d p = random_point(rng, g, lo_u, hi_u);
      const DistanceSample s = grid.sample(p, interp);
      EXPECT_NEAR(s.distance_mm, gw.dot(p - g.origin_mm) + kOffset, 1e-10);
      EXPECT_LT((s.gradient - gw).norm(), 1e-10);
    }
    // Corners of the grid, exactly.
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d ijk((c & 1) ? hi[0] : 0.0, (c & 2) ? hi[1] : 0.0, (c & 4) ? hi[2] : 0.0);
      const Eigen::Vector3d p = g.world_from_index(ijk);
      EXPECT_NEAR(grid.distance(p, interp), gw.dot(p - g.origin_mm) + kOffset, 1e-10);
    }
  }
}

// The analytic gradient is the derivative of the interpolant itself: central differences with
// h = 1e-5 mm (truncation ~h^2 |f'''| < 1e-9, rounding ~1e-16 * 30 / 1e-5 = 3e-10) agree within
// 1e-5 relative. Trilinear points stay 1e-3 index units away from cell faces (the step moves
// the index by at most 2e-5), where its gradient jumps.
TEST(DistanceGrid, GradientMatchesFiniteDifferencesOfInterpolant) {
  const DistanceGrid grid = sphere_grid();
  std::mt19937 rng(4);
  const double h = 1e-5;
  for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
    int checked = 0;
    while (checked < 2000) {
      const Eigen::Vector3d p = random_point(rng, grid.geometry, Eigen::Vector3d::Zero(), index_max(grid.geometry));
      if (interp == GridInterpolation::Trilinear && distance_to_cell_face(grid.geometry, p) < 1e-3) continue;
      const Eigen::Vector3d g = grid.sample(p, interp).gradient;
      const Eigen::Vector3d fd = central_difference(grid, p, interp, h);
      ASSERT_LT((g - fd).norm(), 1e-5 * std::max(1.0, g.norm())) << "at " << p.transpose();
      ++checked;
    }
  }
}

// Catmull-Rom is C1: at a point on an interior cell face, the gradients 1e-9 mm on either side
// (along the axis normal to the face) differ by about 2e-9 |Hessian| < 1e-6. Trilinear gradients
// jump there by O(h |Hessian|), which shows the check can fail.
TEST(DistanceGrid, CatmullRomGradientContinuousAcrossCellFaces) {
  const DistanceGrid grid = sphere_grid();
  const auto& g = grid.geometry;
  std::mt19937 rng(5);
  double max_jump_cubic = 0.0, max_jump_linear = 0.0;
  for (int n = 0; n < 3000; ++n) {
    const int axis = n % 3;
    Eigen::Vector3d u = g.index_from_world(random_shell_point(rng));
    u[axis] = std::round(u[axis]);
    if (u[axis] <= 0.0 || u[axis] >= double(g.size[axis] - 1)) continue;
    const Eigen::Vector3d p = g.world_from_index(u);
    const Eigen::Vector3d e = 1e-9 * g.direction.col(axis);
    for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
      const double jump = (grid.sample(p + e, interp).gradient - grid.sample(p - e, interp).gradient).norm();
      double& m = interp == GridInterpolation::CatmullRom ? max_jump_cubic : max_jump_linear;
      m = std::max(m, jump);
    }
  }
  EXPECT_LT(max_jump_cubic, 1e-6);
  EXPECT_GT(max_jump_linear, 1e-3);
  // Also the faces next to the border, where one side reads a linearly extrapolated ghost sample.
  double max_jump_border = 0.0;
  const Eigen::Vector3d hi = index_max(g);
  for (int n = 0; n < 600; ++n) {
    const int axis = n % 3;
    Eigen::Vector3d u = g.index_from_world(random_point(rng, g, Eigen::Vector3d::Zero(), hi));
    u[axis] = (n / 3) % 2 ? 1.0 : hi[axis] - 1.0;
    const Eigen::Vector3d p = g.world_from_index(u);
    const Eigen::Vector3d e = 1e-9 * g.direction.col(axis);
    max_jump_border = std::max(max_jump_border, (grid.sample(p + e, GridInterpolation::CatmullRom).gradient -
                                                 grid.sample(p - e, GridInterpolation::CatmullRom).gradient)
                                                    .norm());
  }
  EXPECT_LT(max_jump_border, 1e-6);
}

// Outside the box the value is the value at the clamped point plus the distance to it, and the
// gradient is the exact derivative of that. Truths: the clamped point computed independently in
// world coordinates, and the sphere's true distance: it is 1-Lipschitz, so
// sdf(c) + |p - c| >= sdf(p) and the grid never makes the outside look nearer the lumen than it
// is, up to the interpolation error at c. The box holds the ball of radius 14 mm, so c has
// r >= 14 mm and the trilinear bound there is 0.19375 / (14 - 1.245) = 0.0152 mm (Catmull-Rom
// is more accurate, see above).
TEST(DistanceGrid, OutsideTheGridGrowsWithDistanceToTheBox) {
  const DistanceGrid grid = sphere_grid();
  const auto& g = grid.geometry;
  std::mt19937 rng(6);
  const Eigen::Vector3d hi = index_max(g);
  for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
    int checked = 0;
    while (checked < 2000) {
      const Eigen::Vector3d u = Eigen::Vector3d::NullaryExpr([&](Eigen::Index a) {
        return std::uniform_real_distribution<double>(-20.0, hi[a] + 20.0)(rng);
      });
      Eigen::Vector3d uc = u.cwiseMax(Eigen::Vector3d::Zero()).cwiseMin(hi);
      if ((uc - u).norm() < 0.1) continue;  // inside or too near the box to avoid the clamp seam
      const Eigen::Vector3d p = g.world_from_index(u), c = g.world_from_index(uc);
      const DistanceSample s = grid.sample(p, interp);
      const DistanceSample sc = grid.sample(c, interp);
      EXPECT_NEAR(s.distance_mm, sc.distance_mm + (p - c).norm(), 1e-9);
      EXPECT_GE(s.distance_mm, sphere_sdf(p) - 0.0152);
      // Gradient against central differences of the sampled field (same tolerance as inside).
      // Trilinear: the unclamped axes of c must stay off cell faces (the clamped ones sit on the
      // box faces by construction, and the step does not move c along them).
      bool near_face = false;
      for (int a = 0; a < 3; ++a)
        near_face = near_face || (uc[a] == u[a] && std::abs(u[a] - std::round(u[a])) < 1e-3);
      if (interp == GridInterpolation::Trilinear && near_face) continue;
      const Eigen::Vector3d fd = central_difference(grid, p, interp, 1e-5);
      EXPECT_LT((s.gradient - fd).norm(), 1e-5 * std::max(1.0, s.gradient.norm()));
      ++checked;
    }
  }
  // Beyond a corner: value phi(corner) + |p - corner|, gradient the unit vector from the corner.
  const Eigen::Vector3d corner = g.world_from_index(hi);
  const Eigen::Vector3d p = g.world_from_index(hi + Eigen::Vector3d(3.0, 1.0, 2.0));
  const DistanceSample s = grid.sample(p);
  EXPECT_NEAR(s.distance_mm, double(grid.distance_mm.back()) + (p - corner).norm(), 1e-9);
  EXPECT_LT((s.gradient - (p - corner).normalized()).norm(), 1e-12);
}

// Axes of size 1 (a slab, a single voxel) sample without reading past the buffer. Truth: the
// index-space linear field in the plane, plus the distance off the plane.
TEST(DistanceGrid, GridsWithSizeOneAxes) {
  ImageGeometry g;
  g.size = {5, 4, 1};
  g.spacing_mm = {0.5, 0.7, 0.9};
  g.direction = test_rotation();
  g.origin_mm = {1.0, 2.0, 3.0};
  g.validate("slab");
  const DistanceGrid slab = linear_grid(g);
  validate_distance_grid(slab, "slab");
  const Eigen::Vector3d gw = linear_world_gradient(g);  // its k component is irrelevant here
  for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
    const Eigen::Vector3d in_plane = g.world_from_index(Eigen::Vector3d(1.3, 2.6, 0.0));
    const DistanceSample s = slab.sample(in_plane, interp);
    EXPECT_NEAR(s.distance_mm, kIndexSlope.head<2>().dot(Eigen::Vector2d(1.3, 2.6)) + kOffset, 1e-10);
    const Eigen::Vector3d in_plane_gradient = gw - gw.dot(g.direction.col(2)) * g.direction.col(2);
    const Eigen::Vector3d above = in_plane + 2.5 * g.direction.col(2);
    const DistanceSample sa = slab.sample(above, interp);
    EXPECT_NEAR(sa.distance_mm, s.distance_mm + 2.5, 1e-10);
    EXPECT_LT((sa.gradient - (in_plane_gradient + g.direction.col(2))).norm(), 1e-10);
  }
  DistanceGrid voxel;
  voxel.geometry.size = {1, 1, 1};
  voxel.geometry.origin_mm = {4.0, 5.0, 6.0};
  voxel.distance_mm = {-2.0f};
  validate_distance_grid(voxel, "voxel");
  const Eigen::Vector3d p(7.0, 9.0, 6.0);
  for (auto interp : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
    const DistanceSample s = voxel.sample(p, interp);
    EXPECT_NEAR(s.distance_mm, -2.0 + 5.0, 1e-12);
    EXPECT_LT((s.gradient - Eigen::Vector3d(0.6, 0.8, 0.0)).norm(), 1e-12);
    EXPECT_NEAR(voxel.distance(voxel.geometry.origin_mm, interp), -2.0, 1e-12);
  }
}

TEST(DistanceGrid, NonFinitePointGivesNaN) {
  const DistanceGrid grid = sphere_grid();
  const DistanceSample s = grid.sample(Eigen::Vector3d(0.0, std::nan(""), 0.0));
  EXPECT_TRUE(std::isnan(s.distance_mm));
  EXPECT_TRUE(std::isnan(s.gradient[0]));
  EXPECT_TRUE(std::isnan(grid.distance(Eigen::Vector3d(INFINITY, 0.0, 0.0), GridInterpolation::CatmullRom)));
}

TEST(DistanceGrid, ValidationNamesTheFirstNonFiniteVoxelOfALargeGrid) {
  // 40 x 30 x 20 voxels: the scan goes by blocks of 4096; the first offender in voxel order is
  // named, whichever block it falls in and whatever comes after it.
  ImageGeometry g;
  g.size = {40, 30, 20};
  DistanceGrid grid = linear_grid(g);
  validate_distance_grid(grid, "big.mha");
  auto message = [&] { return validation_message(grid, "big.mha"); };
  grid.distance_mm[static_cast<size_t>(g.linear_index(39, 29, 19))] = INFINITY;  // the last voxel
  EXPECT_EQ(message(), "big.mha: voxels: +inf at (39, 29, 19)");
  grid.distance_mm[static_cast<size_t>(g.linear_index(5, 13, 11))] = -std::nanf("");  // block 3
  EXPECT_EQ(message(), "big.mha: voxels: NaN at (5, 13, 11)");
  grid.distance_mm[static_cast<size_t>(g.linear_index(7, 13, 11))] = -INFINITY;  // same block, later
  EXPECT_EQ(message(), "big.mha: voxels: NaN at (5, 13, 11)");
}

TEST(DistanceGrid, ValidationNamesTheFieldAndTheVoxel) {
  ImageGeometry g;
  g.size = {20, 10, 9};
  DistanceGrid grid = linear_grid(g);
  validate_distance_grid(grid, "grid.nrrd");
  auto message = [&] { return validation_message(grid, "grid.nrrd"); };
  grid.distance_mm[static_cast<size_t>(g.linear_index(12, 4, 7))] = std::nanf("");
  EXPECT_EQ(message(), "grid.nrrd: voxels: NaN at (12, 4, 7)");
  grid.distance_mm[static_cast<size_t>(g.linear_index(12, 4, 7))] = 0.0f;
  grid.distance_mm[static_cast<size_t>(g.linear_index(0, 9, 1))] = -INFINITY;
  EXPECT_EQ(message(), "grid.nrrd: voxels: -inf at (0, 9, 1)");
  grid.distance_mm.pop_back();
  EXPECT_EQ(message(), "grid.nrrd: voxels: 1799 values for 1800 voxels");
  grid.geometry.spacing_mm[1] = 0.0;
  EXPECT_NE(message().find("grid.nrrd: spacing:"), std::string::npos) << message();
}

// ---------------------------------------------------------------------------------------------
// Files.

namespace {

fs::path scratch(const std::string& file) {
  // One folder per test: ctest runs tests in parallel.
  const fs::path dir = fs::path(ENDOPROTO_BIN_DIR) / ".." / "tests" / "scratch-distance-grid" /
                       ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::create_directories(dir);
  return dir / file;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

// Write -> read gives the same geometry (to the writers' decimal precision, 1e-6 mm) and the same
// float32 values bit for bit, through NRRD and MetaImage, compressed or not.
TEST(DistanceGridIo, RoundTripNrrdAndMetaImage) {
  const DistanceGrid grid = sphere_grid();
  for (const char* name : {"grid.nrrd", "grid.mha", "grid.nhdr", "grid.mhd"}) {
    for (bool compress : {true, false}) {
      const fs::path path = scratch(name);
      write_distance_grid(path, grid, compress);
      const DistanceGrid back = read_distance_grid(path);
      EXPECT_TRUE(back.geometry.same_grid(grid.geometry)) << name;
      ASSERT_EQ(back.distance_mm.size(), grid.distance_mm.size()) << name;
      EXPECT_EQ(0, std::memcmp(back.distance_mm.data(), grid.distance_mm.data(),
                               grid.distance_mm.size() * sizeof(float)))
          << name << (compress ? " compressed" : " raw");
      // Same field in world space: the sample at a point agrees within the geometry rounding.
      const Eigen::Vector3d p = kCentre + Eigen::Vector3d(kRadius, 0.3, -0.2);
      EXPECT_NEAR(back.distance(p, GridInterpolation::CatmullRom),
                  grid.distance(p, GridInterpolation::CatmullRom), 1e-5)
          << name;
    }
  }
}

// Integer grids from other tools are accepted and converted exactly (|value| < 2^24).
TEST(DistanceGridIo, IntegerVolumesAreConvertedToFloat) {
  ImageGeometry g;
  g.size = {4, 3, 2};
  g.spacing_mm = {0.5, 0.5, 2.0};
  Volume v = make_volume(g, PixelType::Int16);
  for (std::int64_t n = 0; n < g.voxel_count(); ++n) v.as<std::int16_t>()[static_cast<size_t>(n)] = std::int16_t(n * 7 - 80);
  const fs::path path = scratch("int16.nrrd");
  write_volume(path, v);
  const DistanceGrid grid = read_distance_grid(path);
  ASSERT_EQ(grid.distance_mm.size(), 24u);
  for (std::int64_t n = 0; n < 24; ++n) EXPECT_EQ(grid.distance_mm[static_cast<size_t>(n)], float(n * 7 - 80));
}

// A file with a NaN or infinite voxel is refused with the voxel's index.
TEST(DistanceGridIo, NonFiniteVoxelsAreRefusedWithTheirIndex) {
  ImageGeometry g;
  g.size = {20, 10, 9};
  for (const char* name : {"grid.nrrd", "grid.mha"}) {
    Volume v = make_volume(g, PixelType::Float32);
    v.as<float>()[static_cast<size_t>(g.linear_index(12, 4, 7))] = std::nanf("");
    const fs::path path = scratch(name);
    write_volume(path, v);
    EXPECT_EQ(error_of([&] { read_distance_grid(path); }), path.string() + ": voxels: NaN at (12, 4, 7)");
    v.as<float>()[static_cast<size_t>(g.linear_index(12, 4, 7))] = 1.0f;
    v.as<float>()[static_cast<size_t>(g.linear_index(19, 9, 8))] = INFINITY;
    write_volume(path, v);
    EXPECT_EQ(error_of([&] { read_distance_grid(path); }), path.string() + ": voxels: +inf at (19, 9, 8)");
  }
}

// The writer refuses encodings that do not keep the grid exactly, and invalid grids, without
// leaving a file behind.
TEST(DistanceGridIo, WriterRefusesBadExtensionAndInvalidGrid) {
  DistanceGrid grid;
  grid.geometry.size = {2, 2, 2};
  grid.distance_mm.assign(8, 1.0f);
  const fs::path nii = scratch("grid.nii");
  EXPECT_EQ(error_of([&] { write_distance_grid(nii, grid); }),
            nii.string() + ": extension: '.nii' is not a distance grid encoding (use .mha, .mhd, .nrrd or .nhdr)");
  EXPECT_FALSE(fs::exists(nii));
  grid.distance_mm[5] = std::nanf("");
  const fs::path nrrd = scratch("bad.nrrd");
  EXPECT_EQ(error_of([&] { write_distance_grid(nrrd, grid); }), nrrd.string() + ": voxels: NaN at (1, 0, 1)");
  EXPECT_FALSE(fs::exists(nrrd));
  grid.distance_mm.resize(7);
  EXPECT_EQ(error_of([&] { write_distance_grid(nrrd, grid); }), nrrd.string() + ": voxels: 7 values for 8 voxels");
  const fs::path absent = scratch("absent.mha");
  EXPECT_NE(error_of([&] { read_distance_grid(absent); }).find(absent.string() + ": "), std::string::npos);
}

// Real data: VMTK's level set of the aorta lumen, read as a distance grid in LPS, against its
// shipped zero iso-surface (RAS). The surface is a marching-cubes output of this very grid, so
// its vertices lie on cell edges where the trilinear interpolant is zero; the vertices are
// stored as float32 (1.5e-5 mm at 150 mm) and the level set has |gradient| ~ 1, so the
// tolerance is 1e-4 mm. A reader that dropped the direction matrix or the RAS flip would put
// the surface tens of mm off the zero level.
TEST(DistanceGridIo, RealAortaLevelSetVanishesOnItsSurface) {
  const fs::path data = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta";
  const DistanceGrid grid = read_distance_grid(data / "aorta-final-levelset.mha");
  EXPECT_EQ(grid.geometry.size, (std::array<std::int64_t, 3>{157, 393, 34}));
  const std::int64_t negative =
      std::count_if(grid.distance_mm.begin(), grid.distance_mm.end(), [](float x) { return x < 0.0f; });
  EXPECT_EQ(negative, 11590);  // the README's count
  MeshReadOptions options;
  options.file_frame = Frame::RAS;
  const SurfaceMesh surface = read_mesh(data / "aorta-surface.vtp", options);
  ASSERT_EQ(surface.vertices.size(), 6468u);
  ASSERT_EQ(surface.vertex_normals.size(), surface.vertices.size());
  double max_abs = 0.0, min_cos = 1.0, sum_cos = 0.0, max_cubic = 0.0;
  for (size_t n = 0; n < surface.vertices.size(); ++n) {
    const DistanceSample s = grid.sample(surface.vertices[n], GridInterpolation::Trilinear);
    max_abs = std::max(max_abs, std::abs(s.distance_mm));
    max_cubic = std::max(max_cubic, std::abs(grid.distance(surface.vertices[n], GridInterpolation::CatmullRom)));
    const double c = -s.gradient.normalized().dot(surface.vertex_normals[n].normalized());
    min_cos = std::min(min_cos, c);
    sum_cos += c;
  }
  EXPECT_LT(max_abs, 1e-4);
  // The gradient points out of the lumen, the shipped normals into it (README): opposite within
  // the difference between averaged face normals and a per-cell gradient (observed mean cosine
  // 0.99, worst 0.82; a flipped or mis-framed gradient gives negative cosines).
  EXPECT_GT(sum_cos / double(surface.vertices.size()), 0.95);
  EXPECT_GT(min_cos, 0.5);
  // Catmull-Rom is another interpolant of the same samples: near the zero level, not on it
  // (observed 0.10 mm, below a quarter of the 0.88 mm voxel).
  EXPECT_LT(max_cubic, 0.22);
}
