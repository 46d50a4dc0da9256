// Index <-> world transforms and geometry validation.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "formats/error.hpp"
#include "formats/image_geometry.hpp"

using namespace endoproto;

TEST(ImageGeometry, IndexWorldRoundTripWithRotationAndAnisotropy) {
  ImageGeometry g;
  g.size = {10, 20, 30};
  g.spacing_mm = {0.5, 0.8, 1.5};
  g.origin_mm = {-12.0, 4.0, 7.5};
  g.direction = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  g.validate("g");
  const Eigen::Vector3d ijk(3.25, 7.5, 11.0);
  const Eigen::Vector3d p = g.world_from_index(ijk);
  EXPECT_LT((g.index_from_world(p) - ijk).norm(), 1e-12);
  // Moving one index along axis 1 moves spacing[1] mm along direction column 1.
  const Eigen::Vector3d step = g.world_from_index(ijk + Eigen::Vector3d(0, 1, 0)) - p;
  EXPECT_LT((step - 0.8 * g.direction.col(1)).norm(), 1e-12);
}

TEST(ImageGeometry, ValidationRefusesBadHeaders) {
  ImageGeometry g;
  g.size = {100000, 100000, 100000};
  EXPECT_THROW(g.validate("x"), FormatError);
  g.size = {1 << 12, 1 << 12, 1 << 12};  // 2^36 voxels > default 2^30
  EXPECT_THROW(g.validate("x"), FormatError);
  g.size = {4, 4, 0};
  EXPECT_THROW(g.validate("x"), FormatError);
  g.size = {4, 4, 4};
  g.spacing_mm = {1, std::nan(""), 1};
  EXPECT_THROW(g.validate("x"), FormatError);
  g.spacing_mm = {1, 1, -1};
  EXPECT_THROW(g.validate("x"), FormatError);
  g.spacing_mm = {1, 1, 1};
  g.direction(0, 1) = 0.5;
  EXPECT_THROW(g.validate("x"), FormatError);
  EXPECT_FALSE(voxel_count_within(INT64_MAX / 2, 4, 4, INT64_MAX));
}
