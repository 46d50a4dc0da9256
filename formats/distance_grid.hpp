// DistanceGrid: signed Euclidean distance to the duct wall, float32, in mm, on a regular grid
// placed in the project frame (LPS, mm). Sign convention: NEGATIVE INSIDE the lumen, zero on the
// wall, positive in the tissue. The gradient therefore points out of the lumen.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "formats/image_geometry.hpp"

namespace endoproto {

enum class GridInterpolation {
  Trilinear,   // C0: exact at voxel centres, gradient piecewise constant per cell along each axis
  CatmullRom,  // C1 tricubic (Catmull-Rom / Keys a=-0.5): continuous gradient, 4x4x4 support;
               // beyond the border it reads samples extrapolated linearly from the last two, so
               // both interpolants reproduce linear fields exactly everywhere inside the grid
};

struct DistanceSample {
  double distance_mm;          // signed distance
  Eigen::Vector3d gradient;    // d(distance)/d(world), LPS, 1/mm scaled so |g| ~ 1 near the wall
};

struct DistanceGrid {
  ImageGeometry geometry;
  std::vector<float> distance_mm;  // voxel_count() values, i fastest

  // Value and gradient at any LPS point. Outside the grid the point is clamped onto the grid's
  // box and the distance from the point to the box is added, so the field keeps growing away
  // from the data (the duct never extends beyond the grid). The gradient is the exact derivative
  // of the returned value: the interpolant's gradient along the unclamped axes plus the unit
  // vector from the box to the point. A non-finite point gives NaN value and gradient.
  // Needs a validated grid (validate_distance_grid); allocates nothing, so it is safe to call
  // concurrently from many threads.
  DistanceSample sample(const Eigen::Vector3d& world_mm,
                        GridInterpolation interpolation = GridInterpolation::Trilinear) const;
  double distance(const Eigen::Vector3d& world_mm,
                  GridInterpolation interpolation = GridInterpolation::Trilinear) const {
    return sample(world_mm, interpolation).distance_mm;
  }
};

// Throws FormatError(where, ...) on an invalid geometry, a buffer of the wrong size or a
// non-finite value.
void validate_distance_grid(const DistanceGrid& g, std::string_view where);

}  // namespace endoproto
