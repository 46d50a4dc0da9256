// Ducts for the navigation tests, made in memory: a straight tube (analytic, phi = r - R) and the
// S-tube sample case's duct as its phantom designs it (96 x 96 x 128 voxels of 0.5 mm, radius
// 4 mm), its exact signed distance sampled on the grid and its truth centreline (no noise, no
// devoxelisation: the session is under test, not the earlier stages).
#pragma once

#include <cmath>
#include <filesystem>
#include <limits>

#include "formats/centreline.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid.hpp"
#include "stages/phantom/phantom_design.hpp"
#include "stages/phantom/truth_centreline.hpp"
#include "stages/phantom/tube_distance.hpp"

namespace endoproto::testing {

struct Duct {
  DistanceGrid grid;
  Centreline centreline;
};

// Radius `radius_mm` along +z (LPS), the centreline from z = 0 to z = length_mm.
inline Duct straight_tube(double radius_mm = 4.0, double length_mm = 80.0) {
  Duct d;
  DistanceGrid& g = d.grid;
  const auto nz = static_cast<std::int64_t>(std::lround((length_mm + 15.0) / 0.5)) + 1;
  g.geometry.size = {29, 29, nz};
  g.geometry.spacing_mm = {0.5, 0.5, 0.5};
  g.geometry.origin_mm = {-7, -7, -5};
  g.distance_mm.resize(static_cast<std::size_t>(g.geometry.voxel_count()));
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < 29; ++j)
      for (std::int64_t i = 0; i < 29; ++i) {
        const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(i, j, k));
        g.distance_mm[static_cast<std::size_t>(g.geometry.linear_index(i, j, k))] =
            static_cast<float>(std::hypot(p.x(), p.y()) - radius_mm);
      }
  CentrelineBranch b;
  for (int z = 0; z <= static_cast<int>(length_mm); ++z) {
    CentrelinePoint pt;
    pt.position_mm = Eigen::Vector3d(0, 0, z);
    pt.radius_mm = radius_mm;
    b.points.push_back(pt);
  }
  d.centreline.branches.push_back(b);
  build_nodes(d.centreline);
  return d;
}

// The S-tube case's duct (samples/cases/s-tube.mk: --shape s-tube --size 96,96,128 --spacing 0.5
// --radius 4). Outside the wall the distance is clamped to +2 mm (inside, it is exact): the
// contact and its broad phase read it within a link radius (1.5 mm) of the wall, and a
// clamped value is a lower bound, which keeps the broad phase conservative.
inline const Duct& s_tube() {
  static const Duct duct = [] {
    PhantomParams p;
    p.shape = PhantomShape::STube;
    p.size = {96, 96, 128};
    p.spacing_mm = {0.5, 0.5, 0.5};
    p.radius_mm = 4.0;
    const ImageGeometry g = phantom_geometry(p);
    const PhantomDesign design = design_phantom(p, g);
    Eigen::Vector3d lo, hi;
    g.world_bounds(lo, hi);
    constexpr double kBandMm = 2.0;
    const TubeDistanceField field(design.tubes, lo, hi, kBandMm);
    Duct d;
    d.grid.geometry = g;
    d.grid.distance_mm.resize(static_cast<std::size_t>(g.voxel_count()));
    for (std::int64_t k = 0; k < g.size[2]; ++k)
      for (std::int64_t j = 0; j < g.size[1]; ++j)
        for (std::int64_t i = 0; i < g.size[0]; ++i) {
          const double phi = field.signed_distance(g.world_from_index(Eigen::Vector3d(i, j, k)));
          d.grid.distance_mm[static_cast<std::size_t>(g.linear_index(i, j, k))] =
              static_cast<float>(std::min(phi, kBandMm));
        }
    d.centreline = sample_truth_centreline(design, g, 0.25);
    return d;
  }();
  return duct;
}

inline ChainDesign short_design() {
  return read_chain_design(std::filesystem::path(ENDOPROTO_SOURCE_DIR) / "samples/designs/short-10-links.json");
}

}  // namespace endoproto::testing
