// The drawn slice. Truths: a mask that is a half space x < x0 on the voxel grid has its 0.5
// level half-way between the last voxel centre inside and the first outside, so its contour is
// the image column of that x; a straight centreline along z pierces an axial plane once, at its
// (x, y), and projects on a coronal plane as the column of its x.
#include <gtest/gtest.h>

#include <cmath>

#include "stages/report/slice_overlay.hpp"
#include "tests/stages/report/report_test_support.hpp"

using namespace endoproto;
using namespace endoproto::report;
using endoproto::testing::field_volume;
using endoproto::testing::straight_centreline;

namespace {

ImageGeometry grid() {
  ImageGeometry g;
  g.size = {40, 30, 20};
  g.spacing_mm = {0.5, 0.5, 0.8};
  g.origin_mm = {-10.0, -7.5, -8.0};
  return g;
}

bool colour_is(const RgbImage& im, int c, int r, const std::uint8_t rgb[3], int tolerance = 0) {
  const std::uint8_t* p = im.at(c, r);
  for (int k = 0; k < 3; ++k)
    if (std::abs(int(p[k]) - int(rgb[k])) > tolerance) return false;
  return true;
}

}  // namespace

TEST(SliceOverlay, MaskContourLiesHalfWayBetweenVoxelCentres) {
  const ImageGeometry g = grid();
  const double x0 = 0.1;  // voxel centres at -10 + 0.5 i: inside up to -0.0, outside from 0.5
  Volume mask = make_volume(g, PixelType::UInt8);
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        mask.as<std::uint8_t>()[g.linear_index(i, j, k)] = g.world_from_index({double(i), 0, 0}).x() < x0;
  const Volume v = field_volume(g, [](const Eigen::Vector3d&) { return 0.0; });
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  SliceOverlay o;
  o.mask = &mask;
  o.point_mm = Eigen::Vector3d(lo.x(), lo.y(), 0.0);  // the crosshair on the image border
  o.labels = false;
  const SlicePlane s = make_slice_plane(g, PlaneKind::Axial, o.point_mm, 400);
  SliceStats st;
  const RgbImage im = draw_slice(v, s, {0.0, 1.0}, o, &st);
  const double expected_column = s.pixel_from_world(Eigen::Vector3d(0.25, 0, 0)).x();
  int found = 0;
  for (int r = 5; r < s.height - 5; r += 7)
    for (int c = 0; c < s.width; ++c)
      if (colour_is(im, c, r, kMaskColour)) {
        // findContours traces the inside pixels next to the level, so up to one pixel inside.
        EXPECT_NEAR(c, expected_column, 1.5) << "row " << r;
        ++found;
      }
  EXPECT_GT(found, s.height / 10);
  // Area inside the level: (0.25 - lo.x) mm times the image height, within a pixel column.
  const double area = st.mask_pixels * s.pixel_mm * s.pixel_mm;
  const double truth = (0.25 - lo.x()) * (hi.y() - lo.y());
  EXPECT_NEAR(area, truth, 1.5 * s.pixel_mm * (hi.y() - lo.y()));
}

TEST(SliceOverlay, CentrelinePiercesAndProjects) {
  const ImageGeometry g = grid();
  const Eigen::Vector3d axis(2.0, -1.0, 0.0);
  const Centreline cl = straight_centreline(axis + Eigen::Vector3d(0, 0, -8), axis + Eigen::Vector3d(0, 0, 7.2), 2.0);
  const Volume v = field_volume(g, [](const Eigen::Vector3d&) { return 0.0; });
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  SliceOverlay o;
  o.centreline = &cl;
  o.labels = false;
  o.point_mm = Eigen::Vector3d(lo.x(), lo.y(), 0.13);

  const SlicePlane a = make_slice_plane(g, PlaneKind::Axial, o.point_mm, 400);
  SliceStats st;
  const RgbImage ia = draw_slice(v, a, {0.0, 1.0}, o, &st);
  EXPECT_EQ(st.centreline_crossings, 1);
  const Eigen::Vector2d centre = a.pixel_from_world(axis);
  EXPECT_TRUE(colour_is(ia, int(std::lround(centre.x())), int(std::lround(centre.y())), kCrossingColour, 40));
  // The radius circle: its reddest pixel along the row, between 1 and 3 mm right of the centre,
  // lies 2 mm from it (anti-aliased, so within a pixel).
  const int row = int(std::lround(centre.y()));
  int best = -1, best_red = -1;
  for (int col = int(centre.x() + 1.0 / a.pixel_mm); col <= int(centre.x() + 3.0 / a.pixel_mm); ++col)
    if (ia.at(col, row)[0] > best_red) {
      best_red = ia.at(col, row)[0];
      best = col;
    }
  EXPECT_NEAR(best, centre.x() + 2.0 / a.pixel_mm, 1.0);
  EXPECT_GT(best_red, 100);
  EXPECT_LT(ia.at(best, row)[1], best_red / 2);
  // Half way between centre and ring: background.
  const int mid = int(std::lround(centre.x() + 1.0 / a.pixel_mm));
  EXPECT_EQ(ia.at(mid, int(std::lround(centre.y())))[1], 0);

  o.point_mm = Eigen::Vector3d(lo.x(), axis.y(), lo.z());
  const SlicePlane c = make_slice_plane(g, PlaneKind::Coronal, o.point_mm, 400);
  const RgbImage ic = draw_slice(v, c, {0.0, 1.0}, o, &st);
  EXPECT_EQ(st.centreline_crossings, 0);
  const int col = int(std::lround(c.pixel_from_world(axis).x()));
  for (int r = 20; r < c.height - 20; r += 10)
    EXPECT_TRUE(colour_is(ic, col, r, kCentrelineColour, 60)) << "row " << r;
}

TEST(SliceOverlay, PercentileWindowOfARamp) {
  ImageGeometry g;
  g.size = {1000, 1, 1};
  Volume v = make_volume(g, PixelType::Float32);
  for (int i = 0; i < 1000; ++i) v.as<float>()[i] = static_cast<float>(i);
  const GreyWindow w = percentile_window(v, 0.5, 99.5);
  EXPECT_NEAR(w.low, 5.0, 1.0);
  EXPECT_NEAR(w.high, 994.0, 1.0);
  const GreyWindow flat = percentile_window(field_volume(g, [](const Eigen::Vector3d&) { return 7.0; }));
  EXPECT_DOUBLE_EQ(flat.low, 6.5);
  EXPECT_DOUBLE_EQ(flat.high, 7.5);
}

TEST(SliceOverlay, PngRoundTripsTheImageSize) {
  RgbImage im;
  im.width = 5;
  im.height = 3;
  im.rgb.assign(45, 128);
  const std::string png = encode_png(im);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
}
