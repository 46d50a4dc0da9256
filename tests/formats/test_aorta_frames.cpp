// The real MR angiogram and its VMTK surface, read through our readers, overlay in LPS.
// Truth: aorta-surface.vtp is the zero iso-surface of aorta-final-levelset.mha extracted by
// marching cubes on the same grid, so each of its vertices lies on a grid edge where linear
// interpolation of the level set is zero; trilinear sampling reduces to that on an edge. The
// level set sampled at every vertex must therefore vanish up to float32 rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "formats/distance_grid.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

static fs::path aorta_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

static bool require_data() {
  if (fs::exists(aorta_dir() / "aorta-final-levelset.mha")) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << aorta_dir();
  return false;
}

static double max_abs_levelset_at_vertices(const DistanceGrid& grid, const SurfaceMesh& mesh) {
  double worst = 0.0;
  for (const auto& v : mesh.vertices) worst = std::max(worst, std::abs(grid.distance(v)));
  return worst;
}

TEST(AortaFrames, LevelSetVanishesOnTheReferenceSurfaceInLps) {
  if (!require_data()) GTEST_SKIP() << "no " << aorta_dir();
  const Volume levelset = read_volume(aorta_dir() / "aorta-final-levelset.mha");
  DistanceGrid grid{levelset.geometry, levelset.to_float32()};

  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;
  const SurfaceMesh surface = read_mesh(aorta_dir() / "aorta-surface.vtp", ras);
  ASSERT_EQ(surface.vertices.size(), 6468u);

  // The level set's values change by about 1 per voxel near the wall; 1e-3 is float rounding of
  // the vertex positions written as float32 by VTK times that slope.
  EXPECT_LT(max_abs_levelset_at_vertices(grid, surface), 1e-3);

  // Reading the surface as if it were LPS (the mistake of a reader dropping the frame) must not
  // overlay: this proves the test can fail.
  const SurfaceMesh wrong = read_mesh(aorta_dir() / "aorta-surface.vtp");
  EXPECT_GT(max_abs_levelset_at_vertices(grid, wrong), 1.0);
}

TEST(AortaFrames, RawScanIsBrightInsideTheReferenceSurface) {
  if (!require_data()) GTEST_SKIP() << "no " << aorta_dir();
  const Volume scan = read_volume(aorta_dir() / "aorta.mha");
  const Volume levelset = read_volume(aorta_dir() / "aorta-final-levelset.mha");
  ASSERT_TRUE(scan.geometry.same_grid(levelset.geometry));
  // Lumen 1250..2150, background 50..600 (data README): the mean intensity over voxels well
  // inside the segmented lumen must be in the lumen range, and well outside it far below.
  double inside = 0, outside = 0;
  std::int64_t n_in = 0, n_out = 0;
  for (std::int64_t n = 0; n < scan.voxel_count(); ++n) {
    const double phi = levelset.value(n);
    if (phi < -1.0) { inside += scan.value(n); ++n_in; }
    if (phi > 3.0) { outside += scan.value(n); ++n_out; }  // the level set saturates at 3.5 mm
  }
  ASSERT_GT(n_in, 1000);
  EXPECT_GT(inside / n_in, 1100.0);
  EXPECT_LT(outside / n_out, 700.0);
}
