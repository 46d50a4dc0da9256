#include "stages/simulate/follow.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace endoproto::sim {

Eigen::Vector3d DuctPath::point(double a) const {
  const std::size_t n = points_mm.size();
  if (a <= 0.0 || n < 2) return points_mm.front() + a * entry_tangent;
  if (a >= arc_mm.back()) {
    const Eigen::Vector3d d = (points_mm[n - 1] - points_mm[n - 2]).normalized();
    return points_mm[n - 1] + (a - arc_mm.back()) * d;
  }
  const auto it = std::upper_bound(arc_mm.begin(), arc_mm.end(), a);
  const std::size_t i = static_cast<std::size_t>(it - arc_mm.begin());  // arc[i-1] <= a < arc[i]
  const double t = (a - arc_mm[i - 1]) / (arc_mm[i] - arc_mm[i - 1]);
  return points_mm[i - 1] + t * (points_mm[i] - points_mm[i - 1]);
}

// The branches from the source to branch `last`, walking back through the branches ending where
// the current one starts.
static std::vector<std::size_t> branches_to(const Centreline& c, int src, std::size_t last) {
  std::vector<std::size_t> chain{last};
  while (c.branches[chain.back()].start_node != src && chain.size() <= c.branches.size()) {
    const int start = c.branches[chain.back()].start_node;
    bool found = false;
    for (std::size_t b = 0; b < c.branches.size() && !found; ++b)
      if (c.branches[b].end_node == start) {
        chain.push_back(b);
        found = true;
      }
    if (!found) break;
  }
  std::reverse(chain.begin(), chain.end());
  return chain;
}

// The path along `chain` (branches from the source), stopping at `end_mm` on the last branch
// after its point `end_index` when given.
static DuctPath path_along(const Centreline& c, const std::vector<std::size_t>& chain, std::size_t end_index,
                           const Eigen::Vector3d* end_mm) {
  DuctPath p;
  double arc = 0.0;
  auto add = [&](const Eigen::Vector3d& q) {
    if (!p.points_mm.empty()) {
      const double step = (q - p.points_mm.back()).norm();
      if (step <= 1e-9) return;  // a node shared by consecutive branches
      arc += step;
    }
    p.points_mm.push_back(q);
    p.arc_mm.push_back(arc);
  };
  for (std::size_t k = 0; k < chain.size(); ++k) {
    const std::vector<CentrelinePoint>& pts = c.branches[chain[k]].points;
    const std::size_t n = k + 1 < chain.size() || !end_mm ? pts.size() : std::min(pts.size(), end_index + 1);
    for (std::size_t i = 0; i < n; ++i) add(pts[i].position_mm);
  }
  if (end_mm) add(*end_mm);
  if (p.points_mm.size() >= 2) p.entry_tangent = (p.points_mm[1] - p.points_mm[0]).normalized();
  const Eigen::Vector3d t0 = c.branches[chain.front()].points.front().tangent;
  if (t0.norm() > 0.5) p.entry_tangent = t0.normalized();
  return p;
}

// Whether the path to branch b leaves the source along entry_axis (or there is no axis).
static bool leaves_along(const Centreline& c, const std::vector<std::size_t>& to_b, const Eigen::Vector3d* entry_axis) {
  return !entry_axis || branch_start_axis(c.branches[to_b.front()]).dot(*entry_axis) > 0.5;
}

DuctPath farthest_path(const Centreline& c, const Eigen::Vector3d* entry_axis) {
  const int src = c.source_node();
  if (src < 0 || c.branches.empty()) throw std::invalid_argument("centreline without a source");
  std::vector<std::size_t> chain;
  double best_arc = -1.0;
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    if (c.branches[b].points.empty() || !(c.branches[b].points.back().arc_mm > best_arc)) continue;
    std::vector<std::size_t> to_b = branches_to(c, src, b);
    if (!leaves_along(c, to_b, entry_axis)) continue;
    best_arc = c.branches[b].points.back().arc_mm;
    chain = std::move(to_b);
  }
  if (chain.empty()) throw std::invalid_argument("no path leaves the source along the entry axis");
  return path_along(c, chain, 0, nullptr);
}

DuctPath path_to_point(const Centreline& c, const Eigen::Vector3d& target_mm, const Eigen::Vector3d* entry_axis,
                       double* distance_mm) {
  const int src = c.source_node();
  if (src < 0 || c.branches.empty()) throw std::invalid_argument("centreline without a source");
  std::vector<std::size_t> chain;
  std::size_t best_index = 0;
  Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const std::vector<CentrelinePoint>& pts = c.branches[b].points;
    if (pts.empty()) continue;
    // The nearest point of the branch's polyline (a lone point is its own segment).
    double near = std::numeric_limits<double>::infinity();
    std::size_t near_index = 0;
    Eigen::Vector3d near_point = pts.front().position_mm;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d a = pts[i].position_mm;
      const Eigen::Vector3d ab = i + 1 < pts.size() ? Eigen::Vector3d(pts[i + 1].position_mm - a) : Eigen::Vector3d::Zero();
      const double L2 = ab.squaredNorm();
      const double t = L2 > 0.0 ? std::clamp((target_mm - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
      const Eigen::Vector3d q = a + t * ab;
      const double d = (q - target_mm).norm();
      if (d < near) {
        near = d;
        near_index = i;
        near_point = q;
      }
    }
    if (!(near < best)) continue;
    std::vector<std::size_t> to_b = branches_to(c, src, b);
    if (!leaves_along(c, to_b, entry_axis)) continue;
    best = near;
    best_index = near_index;
    best_point = near_point;
    chain = std::move(to_b);
  }
  if (chain.empty()) throw std::invalid_argument("no path leaves the source along the entry axis");
  if (distance_mm) *distance_mm = best;
  return path_along(c, chain, best_index, &best_point);
}

void blend_path_start(DuctPath& path, const Eigen::Vector3d& axis, double span_mm) {
  path.entry_tangent = axis;
  if (path.points_mm.empty() || !(span_mm > 0.0)) return;
  const Eigen::Vector3d origin = path.points_mm.front();
  for (std::size_t i = 0; i < path.points_mm.size() && path.arc_mm[i] < span_mm; ++i) {
    const double s = path.arc_mm[i];
    const double w = 0.5 * (1.0 + std::cos(std::numbers::pi * s / span_mm));
    path.points_mm[i] += w * (origin + s * axis - path.points_mm[i]);
  }
  for (std::size_t i = 1; i < path.points_mm.size(); ++i)
    path.arc_mm[i] = path.arc_mm[i - 1] + (path.points_mm[i] - path.points_mm[i - 1]).norm();
}

void follow_orders(const SimulationModel& model, const DuctPath& path, double insertion_m,
                   Eigen::VectorXd& orders) {
  const ChainModel& c = model.chain;
  const int N = c.n_links;
  double total_mm = 0.0;
  for (int i = 1; i <= N; ++i) total_mm += c.length_m[i] * 1e3;
  Mat3 R = c.base_rotation;
  Vec3 p = c.base_position_m + R.col(2) * insertion_m;  // joint 1, m
  double distal_arc = insertion_m * 1e3 - total_mm;    // arc of joint 1 (proximal end of link 1)
  for (int i = 1; i <= N; ++i) {
    const double L = c.length_m[i];
    distal_arc += L * 1e3;
    // Aim at the next link's distal place: joint i+1 turns about the other axis, so the pair
    // (i, i+1) acts as one universal joint; aiming link i alone would leave the bend its axis
    // cannot make to the next x/y joint, which then starts off the path.
    const double ahead_mm = i < N ? c.length_m[i + 1] * 1e3 : 0.0;
    const Vec3 target = path.point(distal_arc + ahead_mm) * 1e-3;
    Vec3 d = R.transpose() * (target - p);
    double theta = c.axis[i] == JointAxis::X ? std::atan2(-d.y(), d.z()) : std::atan2(d.x(), d.z());
    const double lim = model.joints[i].limit_rad;
    theta = std::clamp(theta, -lim, lim);
    orders[i] = theta;
    R = R * pin_rotation(c.axis[i] == JointAxis::X, std::cos(theta), std::sin(theta));
    p += R.col(2) * L;
  }
}

}  // namespace endoproto::sim
