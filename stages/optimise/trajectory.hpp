// The trajectory an endoscope is pushed along: the centreline path from the source to a target,
// as one polyline in the project frame (LPS, mm).
//
// The paper's level-1 objective counts progress in trajectory point indices (`i`, the highest
// point reached by the head, saturated at the target's index), so the trajectory keeps the
// centreline's own points: the branches from the source to the target's branch end, joined at
// their shared nodes (a node common to two consecutive branches appears once).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/centreline.hpp"

namespace endoproto {

struct Trajectory {
  std::vector<Eigen::Vector3d> points_mm;  // LPS, from the source (index 0) to the path's end
  std::vector<double> arc_mm;              // arc length from the source along the polyline
  int target_index = 0;                    // in [1, size-1]: the point the head must reach
  std::string where;                       // names the source in messages
  // The duct's axis at the source, unit (formats' branch_start_axis of the source branch), and
  // the arc it is fitted over (branch_start_span_mm): the direction a chain enters along. A
  // source off the axis starts the centreline with a hook, whose first tangent is not the duct's.
  // Zero for a trajectory made from a bare polyline: its first segment is taken instead.
  Eigen::Vector3d entry_axis = Eigen::Vector3d::Zero();
  double entry_span_mm = 0.0;

  int size() const { return static_cast<int>(points_mm.size()); }
  double target_arc_mm() const { return arc_mm[static_cast<std::size_t>(target_index)]; }
};

// How the target is chosen on a centreline tree. At most one of branch / point_mm.
struct TrajectoryTarget {
  // The target is the end of this branch (index into Centreline::branches); the path runs from
  // the source through its parent branches.
  std::optional<int> branch;
  // The target is the centreline point nearest this point (LPS, mm); the path runs to the end of
  // that point's branch, the head needing only to reach the target point.
  std::optional<Eigen::Vector3d> point_mm;
  // A target point farther than this from every centreline point is refused as unreachable, mm.
  // Default 10: beyond the widest lumen radius of the aorta (7.6 mm) the point is not in the duct.
  double max_point_offset_mm = 10.0;
};

// With neither branch nor point, the target is the End node farthest from the source along the
// tree (first branch on ties). Throws FormatError(where, field, ...) for an empty centreline
// ("branches"), one without a Source ("nodes"), a branch index out of range or a branch the
// source does not reach ("target_branch"), a target point off the centreline ("target"), and
// anything validate_centreline or the polyline overload refuses.
Trajectory make_trajectory(const Centreline& c, const TrajectoryTarget& target, std::string_view where);

// A trajectory from a polyline (analytic curves). Throws FormatError(where, "points" or
// "target_index", ...) when there are fewer than 2 points, a coordinate is not finite, the
// target index is out of [1, size-1], or the target lies at the source (arc 0).
Trajectory make_trajectory(std::vector<Eigen::Vector3d> points_mm, int target_index, std::string_view where);

}  // namespace endoproto
