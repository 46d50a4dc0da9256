// Fixtures for the mechanical levels' tests: a duct built analytically around a trajectory (the
// signed distance to a tube of constant radius, exact at every voxel centre), its centreline of
// one branch, and short run settings.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include <filesystem>

#include "formats/centreline.hpp"
#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/optimise/phantom_trajectories.hpp"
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

// The CLI tests' duct, written into `dir`: an S-curve (lead 8 mm, two quarter circles of 15 mm
// radius in perpendicular planes, lead 8 mm: 63 mm), its centreline, a tube of 3 mm radius around
// it, and a design of nine links (58 mm: it fits).
struct SCurveDuct {
  std::filesystem::path centreline, grid, design;
};

inline SCurveDuct write_s_curve_duct(const std::filesystem::path& dir) {
  SCurveDuct ph;
  const Trajectory t = s_curve_trajectory(15, 8);
  ph.centreline = dir / "s-curve.json";
  ph.grid = dir / "s-curve.nrrd";
  ph.design = dir / "nine.json";
  write_centreline(ph.centreline, trajectory_centreline(t, 3.0));
  write_distance_grid(ph.grid, tube_grid(t.points_mm, 3.0));
  ChainDesign nine;
  nine.links.lengths_mm = {8, 6, 6, 6, 6, 6, 6, 6, 8};
  write_chain_design(ph.design, nine);
  return ph;
}

}  // namespace endoproto::testing
