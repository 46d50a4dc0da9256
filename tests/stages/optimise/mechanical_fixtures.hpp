// Fixtures for the mechanical levels' tests: a duct built analytically around a trajectory (the
// signed distance to a tube of constant radius, exact at every voxel centre), its centreline of
// one branch, and short run settings.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"
#include "stages/optimise/polyline_distance.hpp"
#include "stages/optimise/trajectory.hpp"

namespace endoproto::testing {

// phi(p) = distance(p, polyline) - radius: negative in the lumen, a tube with rounded ends.
inline DistanceGrid tube_grid(const std::vector<Eigen::Vector3d>& points_mm, double radius_mm,
                              double spacing_mm = 0.5) {
  Eigen::Vector3d lo = points_mm.front(), hi = points_mm.front();
  for (const auto& p : points_mm) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double margin = radius_mm + 3.0;
  lo.array() -= margin;
  hi.array() += margin;
  DistanceGrid g;
  for (int a = 0; a < 3; ++a) g.geometry.size[a] = static_cast<std::int64_t>(std::ceil((hi[a] - lo[a]) / spacing_mm)) + 1;
  g.geometry.spacing_mm = {spacing_mm, spacing_mm, spacing_mm};
  g.geometry.origin_mm = lo;
  g.distance_mm.resize(static_cast<std::size_t>(g.geometry.voxel_count()));
  const PolylineDistance d(points_mm, 0.5, radius_mm + 2.0);
  for (std::int64_t k = 0; k < g.geometry.size[2]; ++k)
    for (std::int64_t j = 0; j < g.geometry.size[1]; ++j)
      for (std::int64_t i = 0; i < g.geometry.size[0]; ++i) {
        const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        g.distance_mm[static_cast<std::size_t>(g.geometry.linear_index(i, j, k))] =
            static_cast<float>(d.distance(p) - radius_mm);
      }
  return g;
}

// One branch through the trajectory's points (radius written for the record).
inline Centreline trajectory_centreline(const Trajectory& t, double radius_mm) {
  Centreline c;
  CentrelineBranch b;
  for (const auto& x : t.points_mm) {
    CentrelinePoint cp;
    cp.position_mm = x;
    cp.radius_mm = radius_mm;
    b.points.push_back(cp);
  }
  c.branches.push_back(std::move(b));
  build_nodes(c);
  return c;
}

}  // namespace endoproto::testing
