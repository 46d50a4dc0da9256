// Physical placement of a regular 3D grid, as ITK defines it, in the project frame (LPS, mm):
//   world_mm = origin_mm + direction * diag(spacing_mm) * (i, j, k)
// where (i, j, k) is the continuous voxel index (integer at voxel centres), i fastest in memory.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>

#include "formats/limits.hpp"

namespace endoproto {

struct ImageGeometry {
  std::array<std::int64_t, 3> size{0, 0, 0};   // voxel counts along i, j, k
  Eigen::Vector3d spacing_mm{1.0, 1.0, 1.0};    // distance between voxel centres along each axis
  Eigen::Vector3d origin_mm{0.0, 0.0, 0.0};     // LPS position of the centre of voxel (0, 0, 0)
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();  // column a: LPS unit vector of axis a

  std::int64_t voxel_count() const { return size[0] * size[1] * size[2]; }
  std::int64_t linear_index(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + size[0] * (j + size[1] * k);
  }
  bool contains_index(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < size[0] && j < size[1] && k < size[2];
  }

  // 3x3 map from continuous index to LPS offset: direction * diag(spacing).
  Eigen::Matrix3d world_from_index_linear() const;
  Eigen::Vector3d world_from_index(const Eigen::Vector3d& ijk) const;
  Eigen::Vector3d index_from_world(const Eigen::Vector3d& world_mm) const;

  // Axis-aligned bounds (LPS, mm) of the voxel centres.
  void world_bounds(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const;

  // Throws FormatError(where, <field>) unless: every size is in [1, limits.max_axis], the voxel
  // count is at most limits.max_voxels (checked without overflow), spacings are finite and > 0,
  // origin and direction are finite, and the direction columns are unit length and mutually
  // orthogonal within 1e-4 (ITK accepts any invertible matrix; scanners write orthonormal ones
  // and a non-orthonormal one in a file is almost always a corrupt header).
  void validate(std::string_view where, const ReadLimits& limits = default_limits()) const;

  bool same_grid(const ImageGeometry& other, double tolerance_mm = 1e-6) const;
};

// Checks that a product of three axis sizes stays within `max_voxels` without overflowing.
bool voxel_count_within(std::int64_t nx, std::int64_t ny, std::int64_t nz, std::int64_t max_voxels);

}  // namespace endoproto
