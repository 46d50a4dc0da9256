#include "stages/render/camera_path.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

namespace {

// Junctions of a centreline coincide within this distance (build_nodes merges at 1e-3 mm).
constexpr double kJunctionTolerance = 1e-2;

struct Piece {
  int branch;
  std::size_t last;  // points [0, last] of the branch
};

}  // namespace

std::vector<Eigen::Vector3d> source_to_branch_end(const Centreline& c, int branch, std::string_view where) {
  if (branch < 0 || branch >= static_cast<int>(c.branches.size()))
    fail(where, "branch", "index " + std::to_string(branch) + " out of range: the centreline has " +
                              std::to_string(c.branches.size()) + " branches");
  const int source = c.source_node();
  std::deque<Piece> pieces;
  std::vector<bool> used(c.branches.size(), false);
  int cur = branch;
  std::size_t last = c.branches[static_cast<std::size_t>(cur)].points.size() - 1;
  for (;;) {
    used[static_cast<std::size_t>(cur)] = true;
    pieces.push_front({cur, last});
    const CentrelineBranch& br = c.branches[static_cast<std::size_t>(cur)];
    const int start = br.start_node;
    if (source < 0 || start < 0 || start == source || br.points.empty()) break;
    // The parent: a branch ending at our start node, else one passing through it.
    int parent = -1;
    std::size_t cut = 0;
    for (std::size_t b = 0; b < c.branches.size() && parent < 0; ++b)
      if (!used[b] && c.branches[b].end_node == start && !c.branches[b].points.empty()) {
        parent = static_cast<int>(b);
        cut = c.branches[b].points.size() - 1;
      }
    const Eigen::Vector3d junction = br.points.front().position_mm;
    for (std::size_t b = 0; b < c.branches.size() && parent < 0; ++b) {
      if (used[b]) continue;
      const auto& pts = c.branches[b].points;
      for (std::size_t i = 0; i < pts.size(); ++i)
        if ((pts[i].position_mm - junction).norm() < kJunctionTolerance) {
          parent = static_cast<int>(b);
          cut = i;
          break;
        }
    }
    if (parent < 0) break;  // not reachable from the source: the flight starts at the branch
    cur = parent;
    last = cut;
  }
  std::vector<Eigen::Vector3d> path;
  for (const Piece& p : pieces) {
    const auto& pts = c.branches[static_cast<std::size_t>(p.branch)].points;
    for (std::size_t i = 0; i <= p.last && i < pts.size(); ++i)
      if (path.empty() || (pts[i].position_mm - path.back()).norm() > 0.0) path.push_back(pts[i].position_mm);
  }
  return path;
}

std::vector<Eigen::Vector3d> transport_up(const std::vector<Eigen::Vector3d>& x,
                                          const std::vector<Eigen::Vector3d>& t,
                                          const Eigen::Vector3d& up0) {
  std::vector<Eigen::Vector3d> r(x.size());
  if (x.empty()) return r;
  r[0] = (up0 - up0.dot(t[0]) * t[0]).normalized();
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    // First reflection in the plane bisecting the two positions, second in the plane that then
    // maps the reflected tangent onto the next one: together a rotation without twist.
    const Eigen::Vector3d v1 = x[i + 1] - x[i];
    const double c1 = v1.squaredNorm();
    Eigen::Vector3d rl = r[i], tl = t[i];
    if (c1 > 0.0) {
      rl = r[i] - (2.0 / c1) * v1.dot(r[i]) * v1;
      tl = t[i] - (2.0 / c1) * v1.dot(t[i]) * v1;
    }
    const Eigen::Vector3d v2 = t[i + 1] - tl;
    const double c2 = v2.squaredNorm();
    Eigen::Vector3d next = c2 > 0.0 ? Eigen::Vector3d(rl - (2.0 / c2) * v2.dot(rl) * v2) : rl;
    // Rounding drifts over thousands of frames: re-orthogonalise to the exact forward.
    next -= next.dot(t[i + 1]) * t[i + 1];
    const double n = next.norm();
    r[i + 1] = n > 1e-12 ? Eigen::Vector3d(next / n) : r[i];
  }
  return r;
}

std::vector<Camera> flythrough_cameras(const Centreline& c, const FlythroughOptions& o,
                                       std::string_view where, std::size_t max_frames) {
  if (!(o.step_mm > 0.0) || !std::isfinite(o.step_mm))
    fail(where, "step_mm", "must be positive (got " + std::to_string(o.step_mm) + ")");
  if (!(o.smoothing_mm >= 0.0) || !std::isfinite(o.smoothing_mm))
    fail(where, "smoothing_mm", "must be >= 0 (got " + std::to_string(o.smoothing_mm) + ")");
  if (!(o.fov_deg > 0.0 && o.fov_deg <= 179.0))
    fail(where, "fov_deg", "must be in (0, 179] degrees (got " + std::to_string(o.fov_deg) + ")");
  const std::vector<Eigen::Vector3d> path = source_to_branch_end(c, o.branch, where);
  const std::string field = "branches[" + std::to_string(o.branch) + "]";
  if (path.size() < 2) fail(where, field, "the path from the source has zero length");
  std::vector<double> arc(path.size(), 0.0);
  for (std::size_t i = 1; i < path.size(); ++i) arc[i] = arc[i - 1] + (path[i] - path[i - 1]).norm();
  const double length = arc.back();
  if (!(length > 0.0) || !std::isfinite(length)) fail(where, field, "the path from the source has zero length");
  const double frames_d = std::floor(length / o.step_mm) + 1.0;
  if (frames_d + 1.0 > static_cast<double>(max_frames))
    fail(where, "step_mm", "a step of " + std::to_string(o.step_mm) + " mm over " + std::to_string(length) +
                               " mm gives more than " + std::to_string(max_frames) + " frames");
  auto at = [&](double s) {
    s = std::clamp(s, 0.0, length);
    const auto it = std::upper_bound(arc.begin(), arc.end(), s);
    const std::size_t j = std::min<std::size_t>(static_cast<std::size_t>(it - arc.begin()), path.size() - 1);
    const std::size_t i = j - 1;
    const double seg = arc[j] - arc[i];
    const double u = seg > 0.0 ? (s - arc[i]) / seg : 0.0;
    return Eigen::Vector3d(path[i] + u * (path[j] - path[i]));
  };
  std::vector<double> stations;
  for (std::size_t k = 0; k < static_cast<std::size_t>(frames_d); ++k)
    stations.push_back(std::min(o.step_mm * static_cast<double>(k), length));
  // The far end is a frame of its own unless the last step landed on it.
  if (length - stations.back() > 1e-9 * std::max(1.0, length)) stations.push_back(length);

  std::vector<Eigen::Vector3d> positions, forwards;
  positions.reserve(stations.size());
  forwards.reserve(stations.size());
  // A chord never shorter than the local segment: with no smoothing the tangent is the segment's.
  const double half = std::max(o.smoothing_mm, 1e-6 * std::max(1.0, length));
  for (double s : stations) {
    positions.push_back(at(s));
    Eigen::Vector3d f = at(s + half) - at(s - half);
    if (!(f.norm() > 0.0)) f = forwards.empty() ? Eigen::Vector3d(path[1] - path[0]) : forwards.back();
    forwards.push_back(f.normalized());
  }
  Eigen::Vector3d up0 = o.initial_up.value_or(Eigen::Vector3d(0, -1, 0));
  if (!up0.allFinite() || (up0 - up0.dot(forwards[0]) * forwards[0]).norm() < 1e-3 * std::max(1.0, up0.norm())) {
    if (o.initial_up) fail(where, "initial_up", "is zero, not finite or parallel to the path's first tangent");
    up0 = Eigen::Vector3d::UnitZ();
  }
  const std::vector<Eigen::Vector3d> ups = transport_up(positions, forwards, up0);
  std::vector<Camera> cams;
  cams.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i)
    cams.push_back(make_camera(positions[i], forwards[i], ups[i], o.fov_deg, where));
  return cams;
}

}  // namespace endoproto::render
