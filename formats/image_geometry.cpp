#include "formats/image_geometry.hpp"

#include <Eigen/LU>
#include <cmath>
#include <string>

#include "formats/error.hpp"

namespace endoproto {

Eigen::Matrix3d ImageGeometry::world_from_index_linear() const {
  return direction * spacing_mm.asDiagonal();
}

Eigen::Vector3d ImageGeometry::world_from_index(const Eigen::Vector3d& ijk) const {
  return origin_mm + world_from_index_linear() * ijk;
}

Eigen::Vector3d ImageGeometry::index_from_world(const Eigen::Vector3d& world_mm) const {
  // direction is orthonormal (validated), so its inverse is its transpose.
  return (direction.transpose() * (world_mm - origin_mm)).cwiseQuotient(spacing_mm);
}

void ImageGeometry::world_bounds(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  lo.setConstant(INFINITY);
  hi.setConstant(-INFINITY);
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d ijk((c & 1) ? double(size[0] - 1) : 0.0, (c & 2) ? double(size[1] - 1) : 0.0,
                              (c & 4) ? double(size[2] - 1) : 0.0);
    const Eigen::Vector3d p = world_from_index(ijk);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
}

bool voxel_count_within(std::int64_t nx, std::int64_t ny, std::int64_t nz, std::int64_t max_voxels) {
  if (nx <= 0 || ny <= 0 || nz <= 0) return false;
  if (nx > max_voxels) return false;
  if (ny > max_voxels / nx) return false;
  const std::int64_t nxy = nx * ny;
  return nz <= max_voxels / nxy;
}

void ImageGeometry::validate(std::string_view where, const ReadLimits& limits) const {
  for (int a = 0; a < 3; ++a) {
    if (size[a] < 1 || size[a] > limits.max_axis)
      fail(where, "size", "axis " + std::to_string(a) + " has " + std::to_string(size[a]) +
                              " voxels (accepted: 1 to " + std::to_string(limits.max_axis) + ")");
  }
  if (!voxel_count_within(size[0], size[1], size[2], limits.max_voxels))
    fail(where, "size",
         std::to_string(size[0]) + " x " + std::to_string(size[1]) + " x " + std::to_string(size[2]) +
             " voxels exceeds the limit of " + std::to_string(limits.max_voxels) + " voxels" +
             (limits.max_voxels_origin.empty() ? std::string() : " (" + limits.max_voxels_origin + ")"));
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(spacing_mm[a]) || spacing_mm[a] <= 0.0)
      fail(where, "spacing", "axis " + std::to_string(a) + " spacing " + std::to_string(spacing_mm[a]) +
                                 " is not a finite positive number");
    if (!std::isfinite(origin_mm[a])) fail(where, "origin", "is not finite");
  }
  if (!direction.allFinite()) fail(where, "direction", "is not finite");
  const Eigen::Matrix3d gram = direction.transpose() * direction;
  if ((gram - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4)
    fail(where, "direction", "columns are not orthonormal");
}

bool ImageGeometry::same_grid(const ImageGeometry& o, double tol) const {
  return size == o.size && (spacing_mm - o.spacing_mm).cwiseAbs().maxCoeff() <= tol &&
         (origin_mm - o.origin_mm).cwiseAbs().maxCoeff() <= tol &&
         (direction - o.direction).cwiseAbs().maxCoeff() <= 1e-6;
}

}  // namespace endoproto
