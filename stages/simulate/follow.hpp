// Trajectory follow-up (paper, section 2.3.3): joint orders computed step by step so that the
// links follow the duct's centreline as the chain advances.
//
// The path is one polyline of the centreline tree, from the source to the farthest end (LPS, mm),
// extended backwards along the entry tangent (the introducer) and forwards along its last
// segment. With the head's distal end at arc s_head (the insertion: the head starts at the
// source), link i's distal end belongs at arc s_head - (L_{i+1} + ... + L_N). Orders are chosen
// link by link from the base, on the kinematic chain built from the orders already chosen: joint
// i turns about its one axis so that link i points as nearly as possible at the place of link
// i+1's distal end on the path (the head: its own), taking the two consecutive joints of
// perpendicular axes as one universal joint: the angle that maximises the alignment is atan2 of
// the target direction in the parent frame projected on the plane normal to the axis, clamped
// to the joint's stop. On a planar arc the bending joints then sit on the path and the others
// within the sagitta of a two-link chord.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "formats/centreline.hpp"
#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim {

struct DuctPath {
  std::vector<Eigen::Vector3d> points_mm;  // LPS, from the source
  std::vector<double> arc_mm;              // arc length from the source, increasing
  Eigen::Vector3d entry_tangent = Eigen::Vector3d::UnitZ();

  // Point at arc length `arc_mm` (extrapolated linearly beyond both ends).
  Eigen::Vector3d point(double arc_mm) const;
};

// The path from the source to the end point of largest arc length, through parent branches.
// With entry_axis (unit), only the paths whose first branch leaves the source within 60 degrees
// of it count: a source inside a tube has branches leaving it both ways, and the chain enters
// along one of them (the overlapping trunks of a raw VMTK centreline all leave the same way).
// Needs a centreline with a source (validated) and, with entry_axis, a path along it; throws
// std::invalid_argument otherwise.
DuctPath farthest_path(const Centreline& c, const Eigen::Vector3d* entry_axis = nullptr);

// The path from the source to the point of the centreline nearest target_mm (LPS), through
// parent branches, ending on that point (which may lie between two samples); with entry_axis,
// among the paths leaving the source along it, as farthest_path. distance_mm, when given,
// receives the target's distance to that point. Throws std::invalid_argument as farthest_path.
DuctPath path_to_point(const Centreline& c, const Eigen::Vector3d& target_mm,
                       const Eigen::Vector3d* entry_axis = nullptr, double* distance_mm = nullptr);

// The path's start drawn onto the entry line: with e(s) = points_mm[0] + s axis (unit), every
// point at arc s < span_mm moves to p(s) + w(s) (e(s) - p(s)), w(s) = (1 + cos(pi s / span)) / 2,
// and the arcs are measured again; entry_tangent becomes axis. The chain leaves its introducer
// on that line: a source given off the duct's axis starts the centreline with a hook to the
// medial line, and joints asked to trace it as they pass the entry swing the whole chain beyond.
void blend_path_start(DuctPath& path, const Eigen::Vector3d& axis, double span_mm);

// Orders (rad) for joints 1..N into orders_rad ([0] untouched), for the chain's current base
// placement and insertion `insertion_m`. Allocates nothing.
void follow_orders(const SimulationModel& model, const DuctPath& path, double insertion_m,
                   Eigen::VectorXd& orders_rad);

}  // namespace endoproto::sim
