#include "stages/render/head_camera.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

DuctEntryPose duct_entry_pose(const Centreline& c, std::string_view where) {
  if (c.source_node() < 0) fail(where, "nodes", "the centreline has no source node");
  // The simulator's entry point and direction.
  if (const std::optional<CentrelineEntry> e = centreline_entry(c)) return {e->source_mm, e->axis};
  fail(where, "branches", "no branch leaves the source with a defined tangent");
}

static Eigen::Matrix3d base_axes(const Eigen::Vector3d& z) {
  const Eigen::Vector3d helper = std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (helper - helper.dot(z) * z).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

std::vector<LinkPose> link_poses(const ChainDesign& design, const DuctEntryPose& entry, double insertion_mm,
                                 const double* angles_deg) {
  const std::vector<double>& len = design.links.lengths_mm;
  if (len.empty()) fail("design", "links.lengths_mm", "the chain has no links");
  Eigen::Matrix3d R = base_axes(entry.tangent);
  Eigen::Vector3d p = entry.source_mm - chain_length_mm(design) * entry.tangent + insertion_mm * entry.tangent;
  std::vector<LinkPose> poses;
  poses.reserve(len.size());
  for (int j = 1; j <= design.link_count(); ++j) {
    if (j > 1) p += R.col(2) * len[static_cast<std::size_t>(j - 2)];
    const double q = angles_deg[j - 1] * std::numbers::pi / 180.0;
    const Eigen::Vector3d axis =
        joint_axis(design, j) == JointAxis::X ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    R = R * Eigen::AngleAxisd(q, axis).toRotationMatrix();
    poses.push_back({p, p + R.col(2) * len[static_cast<std::size_t>(j - 1)], R});
  }
  return poses;
}

HeadPose head_pose(const ChainDesign& design, const DuctEntryPose& entry, double insertion_mm,
                   const double* angles_deg) {
  const std::vector<LinkPose> links = link_poses(design, entry, insertion_mm, angles_deg);
  return {links.back().distal_mm, links.back().axes};
}

std::vector<Camera> head_cameras(const ChainTrajectory& t, const ChainDesign& design,
                                 const DuctEntryPose& entry, double fov_deg, int every,
                                 std::string_view where) {
  validate_trajectory(t, where);
  if (t.links != design.link_count())
    fail(where, "links", "the trajectory has " + std::to_string(t.links) + " links, the design " +
                             std::to_string(design.link_count()));
  if (every < 1) fail(where, "every", "must be >= 1 (got " + std::to_string(every) + ")");
  if (t.samples() == 0) fail(where, "time_s", "the trajectory has no samples");
  std::vector<Camera> cams;
  cams.reserve(t.samples() / static_cast<std::size_t>(every) + 1);
  for (std::size_t s = 0; s < t.samples(); s += static_cast<std::size_t>(every)) {
    const HeadPose h = head_pose(design, entry, t.insertion_mm[s],
                                 t.joint_angle_deg.data() + s * static_cast<std::size_t>(t.links));
    cams.push_back(make_camera(h.tip_mm, h.axes.col(2), h.axes.col(1), fov_deg,
                               std::string(where) + ": sample " + std::to_string(s)));
  }
  return cams;
}

}  // namespace endoproto::render
