#include "stages/optimise/trajectory.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "formats/error.hpp"

namespace endoproto {

namespace {

// Node positions shared by consecutive branches coincide within this (build_nodes merges at
// 1e-3 mm by default).
constexpr double kJoinTolerance_mm = 1e-3;

struct PathPiece {
  int branch;
  std::size_t last_point;  // inclusive
};

// Branches from the source to `node`, in order. Returns false when the source does not reach it.
bool path_to_node(const Centreline& c, int node, int source, std::vector<PathPiece>& out, int depth) {
  if (node == source) return true;
  if (depth > static_cast<int>(c.branches.size())) return false;  // a cycle: not a tree
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const CentrelineBranch& br = c.branches[b];
    if (br.end_node != node) continue;
    if (path_to_node(c, br.start_node, source, out, depth + 1)) {
      out.push_back({static_cast<int>(b), br.points.size() - 1});
      return true;
    }
  }
  // A branch may start on the middle of another one (recompute_arc_and_tangents' attachments).
  if (node < 0 || static_cast<std::size_t>(node) >= c.nodes.size()) return false;
  const Eigen::Vector3d& p = c.nodes[static_cast<std::size_t>(node)].position_mm;
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const CentrelineBranch& br = c.branches[b];
    if (br.end_node == node) continue;
    for (std::size_t k = 1; k + 1 < br.points.size(); ++k) {
      if ((br.points[k].position_mm - p).norm() > kJoinTolerance_mm) continue;
      if (path_to_node(c, br.start_node, source, out, depth + 1)) {
        out.push_back({static_cast<int>(b), k});
        return true;
      }
    }
  }
  return false;
}

std::string point_text(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s.precision(6);
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

}  // namespace

Trajectory make_trajectory(std::vector<Eigen::Vector3d> points_mm, int target_index, std::string_view where) {
  if (points_mm.size() < 2)
    fail(where, "points", "a trajectory needs at least 2 points (got " + std::to_string(points_mm.size()) + ")");
  Trajectory t;
  t.where = std::string(where);
  t.arc_mm.resize(points_mm.size(), 0.0);
  for (std::size_t i = 0; i < points_mm.size(); ++i) {
    if (!points_mm[i].allFinite()) fail(where, "points[" + std::to_string(i) + "]", "coordinate is not finite");
    if (i > 0) t.arc_mm[i] = t.arc_mm[i - 1] + (points_mm[i] - points_mm[i - 1]).norm();
  }
  if (target_index < 1 || target_index >= static_cast<int>(points_mm.size()))
    fail(where, "target_index",
         "must lie in [1, " + std::to_string(points_mm.size() - 1) + "] (got " + std::to_string(target_index) + ")");
  if (!(t.arc_mm[static_cast<std::size_t>(target_index)] > 0.0))
    fail(where, "target_index", "the target lies at the source (arc 0 mm): nothing to reach");
  t.points_mm = std::move(points_mm);
  t.target_index = target_index;
  return t;
}

Trajectory make_trajectory(const Centreline& c, const TrajectoryTarget& target, std::string_view where) {
  if (c.branches.empty()) fail(where, "branches", "the centreline is empty");
  validate_centreline(c, where);
  const int source = c.source_node();
  if (source < 0) fail(where, "nodes", "no Source node: the trajectory has no start");
  if (target.branch && target.point_mm) fail(where, "target", "give a target branch or a target point, not both");

  std::vector<PathPiece> path;
  std::optional<std::pair<int, std::size_t>> target_point;  // (branch, point) of a target point
  if (target.branch) {
    const int b = *target.branch;
    if (b < 0 || static_cast<std::size_t>(b) >= c.branches.size())
      fail(where, "target_branch",
           "must lie in [0, " + std::to_string(c.branches.size() - 1) + "] (got " + std::to_string(b) + ")");
    if (!path_to_node(c, c.branches[static_cast<std::size_t>(b)].end_node, source, path, 0))
      fail(where, "target_branch", "branch " + std::to_string(b) + " is not reachable from the source");
  } else if (target.point_mm) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t b = 0; b < c.branches.size(); ++b) {
      std::vector<PathPiece> probe;
      if (!path_to_node(c, c.branches[b].end_node, source, probe, 0)) continue;
      for (std::size_t k = 0; k < c.branches[b].points.size(); ++k) {
        const double d = (c.branches[b].points[k].position_mm - *target.point_mm).norm();
        if (d < best) {
          best = d;
          target_point = {static_cast<int>(b), k};
        }
      }
    }
    if (!target_point)
      fail(where, "target", "no branch of the centreline is reachable from the source");
    if (best > target.max_point_offset_mm) {
      std::ostringstream s;
      s.precision(4);
      s << "point " << point_text(*target.point_mm) << " is " << best << " mm from the centreline (more than "
        << target.max_point_offset_mm << " mm): unreachable along it";
      fail(where, "target", s.str());
    }
    path_to_node(c, c.branches[static_cast<std::size_t>(target_point->first)].end_node, source, path, 0);
  } else {
    double farthest = -1.0;
    for (std::size_t b = 0; b < c.branches.size(); ++b) {
      const CentrelineBranch& br = c.branches[b];
      if (br.end_node < 0 || c.nodes[static_cast<std::size_t>(br.end_node)].kind != NodeKind::End) continue;
      std::vector<PathPiece> probe;
      if (!path_to_node(c, br.end_node, source, probe, 0)) continue;
      if (br.points.back().arc_mm > farthest) {
        farthest = br.points.back().arc_mm;
        path = probe;
      }
    }
    if (path.empty()) fail(where, "nodes", "no End node is reachable from the source");
  }

  std::vector<Eigen::Vector3d> points;
  int target_index = -1;
  for (const PathPiece& piece : path) {
    const CentrelineBranch& br = c.branches[static_cast<std::size_t>(piece.branch)];
    for (std::size_t k = 0; k <= piece.last_point; ++k) {
      const Eigen::Vector3d& p = br.points[k].position_mm;
      const bool joins = k == 0 && !points.empty() && (points.back() - p).norm() <= kJoinTolerance_mm;
      if (!joins) points.push_back(p);
      if (target_point && target_point->first == piece.branch && target_point->second == k)
        target_index = static_cast<int>(points.size()) - 1;
    }
  }
  if (!target_point) target_index = static_cast<int>(points.size()) - 1;
  if (points.size() < 2) fail(where, "branches", "the path from the source to the target has a single point");
  if (target_index == 0) fail(where, "target", "the target is the source itself: nothing to reach");
  Trajectory t = make_trajectory(std::move(points), target_index, where);
  const CentrelineBranch& first = c.branches[static_cast<std::size_t>(path.front().branch)];
  t.entry_axis = branch_start_axis(first);
  t.entry_span_mm = branch_start_span_mm(first);
  return t;
}

}  // namespace endoproto
