// Sub-voxel centring of centreline points on a DistanceGrid (LPS, mm; distance negative inside).
//
// A point is moved to the centre of the duct's cross-section in the plane normal to its tangent:
// rays are cast in that plane to the wall (the zero crossing of the C1 Catmull-Rom interpolant,
// bracketed by sphere tracing), a circle is fitted to the hits (Kasa's algebraic fit, exact for
// points on any arc of a circle), and the point moves to the circle's centre; a few rounds make
// the rays symmetric about the centre, so the result is also the centre of an elliptic or
// irregular section. This uses the distance only near the wall, where a devoxelised grid is exact
// (its narrow band); the EDT far inside the lumen may be off by half a voxel and would bias a
// centring that climbs the distance ridge (which, on a sampled cone-shaped ridge, is also
// quantised to voxel centres by trilinear interpolation).
//
// Rays that meet the "wall" within one voxel of the grid's box of voxel centres, or beyond it,
// are dropped: the duct continues beyond the scan there (an opening) and the box is no wall, nor
// the cap that closes a grid padded beyond the scan.
#pragma once

#include <Eigen/Core>

#include "formats/distance_grid.hpp"

namespace endoproto {

struct WallHit {
  bool found = false;        // a zero crossing within the search length
  bool at_border = false;    // the crossing lies within a voxel of the box's faces or beyond
  double distance_mm = 0.0;  // from the ray's origin
};

// First wall crossing along p + s * dir (dir unit), 0 < s <= max_mm. A point already outside
// the lumen gives found = true at distance 0.
WallHit cast_to_wall(const DistanceGrid& grid, const Eigen::Vector3d& p, const Eigen::Vector3d& dir,
                     double max_mm);

struct CrossSection {
  bool ok = false;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // LPS mm, in the plane through p normal to t
  double radius_mm = 0.0;                            // of the fitted circle
  int hits = 0;        // wall hits kept by the fit
  int valid = 0;       // rays that met the wall (not the grid's border)
  int missed = 0;      // rays that met no wall within reach (escaped down a branch)
  double moved_mm = 0.0;  // distance from p to the centre

  // The section is a clean round (or elliptic) one: every ray met the wall, at most one hit was
  // dropped, and p was already centred within `tol_mm`. False inside junctions.
  bool clean(double tol_mm) const { return ok && missed == 0 && hits >= valid - 1 && moved_mm <= tol_mm; }
};

// Centres p in the plane normal to t (unit). `scale_mm` is the expected duct radius (it sets the
// ray length: 3 scale + 4 voxels). Fails (ok = false) when p is outside the lumen, fewer than six
// rays hit the wall, the hits leave a gap of more than half a turn, or the centre would leave the
// lumen or move by more than max(scale, 2 voxels): the point is then best left where it is
// (bifurcations, blind caps).
CrossSection centre_cross_section(const DistanceGrid& grid, const Eigen::Vector3d& p,
                                  const Eigen::Vector3d& t, double scale_mm, int rounds = 3);

// Elongation of the section through p normal to t: sqrt of the ratio of the principal variances
// of the wall hits of 16 rays (1 for a round section, a/b for an ellipse, to within the rays'
// sampling); 0 when fewer than six rays meet the wall.
double section_aspect(const DistanceGrid& grid, const Eigen::Vector3d& p, const Eigen::Vector3d& t, double scale_mm);

// Radius of the largest sphere centred at c inside the lumen, the smaller of two estimates:
//  - the whole sphere's: the shortest wall distance over all directions about c (a lattice of 32
//    directions and a pattern search from the best ones), averaged over a patch of about a voxel
//    about the touching point; it finds a touching point anywhere (ahead of c at a bifurcation's
//    carina, off the normal plane inside a bend);
//  - the cross-section's: rings of rays in the normal plane of t and in cones at 30 and 60
//    degrees about it, each ring's distances averaged over neighbouring rays, and along +-t; exact
//    on a tube, where the patch above is inflated by the wall's tilt along the axis.
// The averages temper wall noise and the facets of a devoxelised surface. This is the radius VMTK
// reports (the distance from the Voronoi vertex to the nearest surface points). Rays ending at the
// grid's border do not count. Uses only the near-wall distance, for the reason above; falls back
// to -distance(c) when no ray hits a wall. Never negative; 0 only for c outside the lumen (or on a
// crop plane with no wall hit).
// ignore_side +1 (-1) leaves out the rays pointing ahead of (behind) the normal plane of t: at
// the crop plane of a flat end the plane is no wall of the duct.
double inscribed_radius(const DistanceGrid& grid, const Eigen::Vector3d& c, const Eigen::Vector3d& t,
                        double scale_mm, int ignore_side = 0);

// True when p lies in the box of voxel centres, within tol_voxels voxels.
bool inside_grid_box(const ImageGeometry& g, const Eigen::Vector3d& p, double tol_voxels = 1e-3);

// Where p + s dir (s >= 0) leaves the box of voxel centres; -1 when p is outside or dir points
// nowhere out (s is in mm).
double exit_distance_from_box(const ImageGeometry& g, const Eigen::Vector3d& p, const Eigen::Vector3d& dir);

}  // namespace endoproto
