// Slice planes and their sampling. Truths: trilinear interpolation reproduces a linear field
// exactly, so a slice of a volume holding world x (or y, z) must show world x of each pixel's
// centre, to float precision, whatever the scan's direction matrix; the radiological layout is
// then read off the values.
#include <gtest/gtest.h>

#include <cmath>

#include "stages/report/slice_plane.hpp"
#include "tests/stages/report/report_test_support.hpp"

using namespace endoproto;
using namespace endoproto::report;
using endoproto::testing::field_volume;

namespace {

// A scan stored as the VMTK aorta is: i towards patient right, j anterior, k superior, with
// anisotropic voxels.
ImageGeometry flipped_geometry() {
  ImageGeometry g;
  g.size = {9, 11, 7};
  g.spacing_mm = {0.5, 0.7, 1.1};
  g.origin_mm = {3.0, -2.0, 10.0};
  g.direction = Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal();
  return g;
}

}  // namespace

TEST(SlicePlane, SamplesLinearFieldsExactlyUnderAFlippedDirectionMatrix) {
  const ImageGeometry g = flipped_geometry();
  const Eigen::Vector3d point = g.world_from_index({4.0, 5.0, 3.3});
  for (int axis = 0; axis < 3; ++axis) {
    const Volume v = field_volume(g, [&](const Eigen::Vector3d& p) { return p[axis]; });
    for (PlaneKind kind : {PlaneKind::Axial, PlaneKind::Coronal, PlaneKind::Sagittal}) {
      const SlicePlane s = make_slice_plane(g, kind, point, 64);
      const std::vector<float> img = sample_slice(v, s);
      int checked = 0;
      for (int r = 0; r < s.height; ++r)
        for (int c = 0; c < s.width; ++c) {
          const float x = img[static_cast<std::size_t>(r) * s.width + c];
          ASSERT_FALSE(std::isnan(x)) << plane_name(kind) << " pixel " << c << "," << r;
          EXPECT_NEAR(x, s.world_from_pixel(c, r)[axis], 1e-4) << plane_name(kind) << " axis " << axis;
          ++checked;
        }
      EXPECT_GT(checked, 100);
      // The plane passes through the point.
      EXPECT_NEAR(s.offset_mm(point), 0.0, 1e-12);
    }
  }
}

TEST(SlicePlane, RadiologicalLayout) {
  const ImageGeometry g = flipped_geometry();
  const Eigen::Vector3d point = g.world_from_index({4.0, 5.0, 3.0});
  const Volume vx = field_volume(g, [](const Eigen::Vector3d& p) { return p.x(); });
  const Volume vy = field_volume(g, [](const Eigen::Vector3d& p) { return p.y(); });
  const Volume vz = field_volume(g, [](const Eigen::Vector3d& p) { return p.z(); });
  auto at = [](const std::vector<float>& img, const SlicePlane& s, int c, int r) {
    return img[static_cast<std::size_t>(r) * s.width + c];
  };
  // Axial: patient left (+x) to the image right, posterior (+y) down.
  SlicePlane a = make_slice_plane(g, PlaneKind::Axial, point, 64);
  EXPECT_LT(at(sample_slice(vx, a), a, 0, 0), at(sample_slice(vx, a), a, a.width - 1, 0));
  EXPECT_LT(at(sample_slice(vy, a), a, 0, 0), at(sample_slice(vy, a), a, 0, a.height - 1));
  // Coronal: superior up.
  SlicePlane c = make_slice_plane(g, PlaneKind::Coronal, point, 64);
  EXPECT_GT(at(sample_slice(vz, c), c, 0, 0), at(sample_slice(vz, c), c, 0, c.height - 1));
  // Sagittal: posterior to the image right, superior up.
  SlicePlane s = make_slice_plane(g, PlaneKind::Sagittal, point, 64);
  EXPECT_LT(at(sample_slice(vy, s), s, 0, 0), at(sample_slice(vy, s), s, s.width - 1, 0));
  EXPECT_GT(at(sample_slice(vz, s), s, 0, 0), at(sample_slice(vz, s), s, 0, s.height - 1));
}

TEST(SlicePlane, CoversTheBoxOfVoxelCentresWithSquarePixels) {
  const ImageGeometry g = flipped_geometry();
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const SlicePlane s = make_slice_plane(g, PlaneKind::Axial, 0.5 * (lo + hi), 100);
  // Longer side: y, (11 - 1) * 0.7 = 7 mm over 100 pixels.
  EXPECT_EQ(s.height, 100);
  EXPECT_NEAR(s.pixel_mm, 7.0 / 99.0, 1e-12);
  EXPECT_EQ(s.width, static_cast<int>(std::floor(4.0 / s.pixel_mm + 1e-9)) + 1);
  EXPECT_NEAR(s.world_from_pixel(0, 0).x(), lo.x(), 1e-12);
  EXPECT_NEAR(s.world_from_pixel(0, 0).y(), lo.y(), 1e-12);
  EXPECT_NEAR(s.world_from_pixel(0, s.height - 1).y(), hi.y(), 1e-9);
  EXPECT_LE(s.world_from_pixel(s.width - 1, 0).x(), hi.x() + 1e-9);
}

TEST(SlicePlane, OutsideTheVolumeIsNaN) {
  const ImageGeometry g = flipped_geometry();
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const Volume v = field_volume(g, [](const Eigen::Vector3d&) { return 1.0; });
  const SlicePlane s = make_slice_plane(g, PlaneKind::Axial, Eigen::Vector3d(0, 0, hi.z() + 0.1), 32);
  for (float x : sample_slice(v, s)) EXPECT_TRUE(std::isnan(x));
  const SlicePlane top = make_slice_plane(g, PlaneKind::Axial, Eigen::Vector3d(0, 0, hi.z()), 32);
  for (float x : sample_slice(v, top)) EXPECT_FLOAT_EQ(x, 1.0f);
}
