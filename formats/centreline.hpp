// Centreline: the duct's medial line as a graph of branches, in the project frame (LPS, mm).
//
// Nodes are the source (where the endoscope enters), bifurcations, and ends. Each branch runs
// from one node to another as a polyline; consecutive branches share their node's position as
// first/last point. A raw VMTK centreline (several polylines from one source, overlapping along
// the trunk) reads as one branch per polyline with nodes merged at coincident end points.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

namespace endoproto {

struct CentrelinePoint {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double radius_mm = 0.0;       // maximum inscribed sphere radius at this point
  double arc_mm = 0.0;          // arc length from the source along the tree
  Eigen::Vector3d tangent = Eigen::Vector3d::Zero();  // unit, pointing away from the source
};

enum class NodeKind { Source, Bifurcation, End };

struct CentrelineNode {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  NodeKind kind = NodeKind::End;
};

struct CentrelineBranch {
  std::vector<CentrelinePoint> points;  // from start_node towards end_node
  int start_node = -1;                  // index into Centreline::nodes
  int end_node = -1;
};

struct Centreline {
  std::vector<CentrelineNode> nodes;
  std::vector<CentrelineBranch> branches;

  int source_node() const;  // index of the Source node, -1 if none
  std::size_t point_count() const;
};

// Recomputes tangents (central differences between the nearest distinct neighbours, one-sided at
// the ends, unit length; zero for a branch whose points all coincide) and arc length (mm) for
// every branch: a branch's arc starts at its start node's arc (0 at the source, the parent
// branch's end arc for a child branch, the parent's arc at that point for a branch starting on
// the middle of another, within 1e-3 mm). Branches the source cannot reach start at 0.
void recompute_arc_and_tangents(Centreline& c);

// Rebuilds nodes from branch end points: end points closer than `merge_tolerance_mm` become one
// node. The node of the first branch's first point is the Source; nodes met by two or more
// branch ends (two: a pass-through joint) or lying on the middle of another branch are
// Bifurcations, others Ends. Only end points merge, so the overlapping trunks of a raw VMTK
// centreline stay separate branches sharing the Source. Branches reached from the Source through
// their end node are reversed, so every branch runs away from it. Then recomputes arc lengths and
// tangents.
void build_nodes(Centreline& c, double merge_tolerance_mm = 1e-3);

// Throws FormatError(where, field, ...) on non-finite values, negative radii, branches with fewer
// than 2 points, node indices out of range, or more than one Source; the field is a path such as
// "branches[2].points[5].radius_mm".
void validate_centreline(const Centreline& c, std::string_view where);

// Index of the branch a chain enters along: the first branch with points leaving the Source
// node; -1 when there is none (or no Source).
int source_branch_index(const Centreline& c);

// The duct's axis where `branch` starts (unit, along the branch; zero when its points give no
// direction): the principal direction of its points within max(2 mm, two inscribed radii at the
// start) of it. This, not the first point's tangent, is the direction a chain enters along: a
// source given off the duct's axis starts the centreline with a short hook to the medial line
// (the aorta sample's turns 90 degrees within a millimetre).
Eigen::Vector3d branch_start_axis(const CentrelineBranch& branch);
// The arc length over which branch_start_axis fits its line: max(2 mm, two inscribed radii at
// the branch's start); 2 mm for a branch without points.
double branch_start_span_mm(const CentrelineBranch& branch);

// Where a chain enters the duct: the first point of the source branch (source_branch_index),
// the duct's axis there (branch_start_axis) and the arc length that axis is fitted over
// (branch_start_span_mm).
struct CentrelineEntry {
  int branch = -1;
  Eigen::Vector3d source_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  // unit
  double span_mm = 0.0;
};
// nullopt when no branch with points leaves the Source, or when its points give no direction.
std::optional<CentrelineEntry> centreline_entry(const Centreline& c);

// LPS <-> RAS flip (x and y negated) of every point position, tangent and node position.
void convert_centreline_frame(Centreline& c, bool flip_xy);

}  // namespace endoproto
