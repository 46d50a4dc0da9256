// A distance grid of a planar wall for the contact tests: phi(p) = normal . p - offset_mm (mm,
// normal a unit vector), the lumen where phi < 0. Linear, so both interpolants reproduce it
// exactly away from the grid's border.
#pragma once

#include <array>
#include <cstdint>

#include "formats/distance_grid.hpp"

namespace endoproto::testing {

inline DistanceGrid plane_grid(const Eigen::Vector3d& normal, double offset_mm, std::array<std::int64_t, 3> size,
                               const Eigen::Vector3d& spacing_mm, const Eigen::Vector3d& origin_mm) {
  DistanceGrid g;
  g.geometry.size = size;
  g.geometry.spacing_mm = spacing_mm;
  g.geometry.origin_mm = origin_mm;
  g.distance_mm.resize(static_cast<size_t>(g.geometry.voxel_count()));
  for (std::int64_t k = 0; k < size[2]; ++k)
    for (std::int64_t j = 0; j < size[1]; ++j)
      for (std::int64_t i = 0; i < size[0]; ++i)
        g.distance_mm[static_cast<size_t>(g.geometry.linear_index(i, j, k))] = static_cast<float>(
            normal.dot(g.geometry.world_from_index(Eigen::Vector3d(i, j, k))) - offset_mm);
  return g;
}

}  // namespace endoproto::testing
