#include "stages/render/overview_scene.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

std::vector<TubeSegment> centreline_tubes(const Centreline& c, double display_radius_mm, std::string_view where) {
  if (!(display_radius_mm > 0.0) || !std::isfinite(display_radius_mm))
    fail(where, "tube_radius", "must be > 0 (got " + std::to_string(display_radius_mm) + ")");
  std::vector<TubeSegment> tubes;
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const std::vector<CentrelinePoint>& pts = c.branches[b].points;
    for (std::size_t i = 1; i < pts.size(); ++i) {
      const CentrelinePoint &p = pts[i - 1], &q = pts[i];
      if ((q.position_mm - p.position_mm).norm() <= 0.0) continue;
      TubeSegment t;
      t.a_mm = p.position_mm;
      t.b_mm = q.position_mm;
      t.radius_a_mm = t.radius_b_mm = display_radius_mm;
      t.value_a = p.radius_mm;
      t.value_b = q.radius_mm;
      t.object = static_cast<int>(b);
      tubes.push_back(t);
    }
  }
  return tubes;
}

double default_centreline_tube_radius(const Centreline& c, double mm_per_pixel) {
  std::vector<double> r;
  for (const CentrelineBranch& b : c.branches)
    for (const CentrelinePoint& p : b.points)
      if (p.radius_mm > 0.0 && std::isfinite(p.radius_mm)) r.push_back(p.radius_mm);
  double median = 0.0;
  if (!r.empty()) {
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
    median = r[r.size() / 2];
  }
  return std::max(0.2 * median, 1.5 * mm_per_pixel);
}

std::pair<double, double> radius_range(const Centreline& c) {
  bool any = false;
  double lo = 0.0, hi = 0.0;
  for (const CentrelineBranch& b : c.branches)
    for (const CentrelinePoint& p : b.points) {
      if (!std::isfinite(p.radius_mm)) continue;
      lo = any ? std::min(lo, p.radius_mm) : p.radius_mm;
      hi = any ? std::max(hi, p.radius_mm) : p.radius_mm;
      any = true;
    }
  return {lo, hi};
}

std::vector<TubeSegment> chain_tubes(const ChainTrajectory& t, const ChainDesign& design, const DuctEntryPose& entry,
                                     std::size_t sample, std::string_view where) {
  if (t.links != design.link_count())
    fail(where, "links", "the trajectory has " + std::to_string(t.links) + " links, the design " +
                             std::to_string(design.link_count()));
  if (sample >= t.samples())
    fail(where, "time_s", "sample " + std::to_string(sample) + " out of range (" + std::to_string(t.samples()) +
                              " samples)");
  const std::size_t n = static_cast<std::size_t>(t.links);
  const std::vector<LinkPose> poses =
      link_poses(design, entry, t.insertion_mm[sample], t.joint_angle_deg.data() + sample * n);
  std::vector<TubeSegment> tubes(n);
  for (std::size_t j = 0; j < n; ++j) {
    TubeSegment& s = tubes[j];
    s.a_mm = poses[j].proximal_mm;
    s.b_mm = poses[j].distal_mm;
    s.radius_a_mm = s.radius_b_mm = 0.5 * design.links.diameter_mm;
    s.value_a = s.value_b = t.contact_force_N[sample * n + j];
    s.object = static_cast<int>(j + 1);
  }
  return tubes;
}

std::size_t nearest_sample(const ChainTrajectory& t, double time_s, std::string_view where) {
  if (t.samples() == 0) fail(where, "time_s", "the trajectory has no samples");
  if (!std::isfinite(time_s) || time_s < t.time_s.front() - 1e-9)
    fail(where, "time_s", "time " + std::to_string(time_s) + " s is before the trajectory's start (" +
                              std::to_string(t.time_s.front()) + " s)");
  // Times are non-decreasing (validate_trajectory).
  const auto it = std::lower_bound(t.time_s.begin(), t.time_s.end(), time_s);
  std::size_t k = static_cast<std::size_t>(it - t.time_s.begin());
  if (k == t.samples()) return k - 1;
  if (k > 0 && time_s - t.time_s[k - 1] <= t.time_s[k] - time_s) --k;
  return k;
}

double max_contact_force(const ChainTrajectory& t) {
  double m = 0.0;
  for (double f : t.contact_force_N) m = std::max(m, f);
  return m;
}

Eigen::AlignedBox3d scene_box(const SurfaceMesh& mesh, const std::vector<TubeSegment>& tubes) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
  for (const TubeSegment& s : tubes) {
    box.extend(s.a_mm - Eigen::Vector3d::Constant(s.radius_a_mm));
    box.extend(s.a_mm + Eigen::Vector3d::Constant(s.radius_a_mm));
    box.extend(s.b_mm - Eigen::Vector3d::Constant(s.radius_b_mm));
    box.extend(s.b_mm + Eigen::Vector3d::Constant(s.radius_b_mm));
  }
  return box;
}

}  // namespace endoproto::render
