#include "stages/render/moving_duct.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "formats/error.hpp"

namespace endoproto::render {

namespace {

// Newton steps of a vertex onto a grid sequence's blended zero level: the fields are distances
// (|grad| about 1), so each step removes the error but for the field's curvature; three leave it
// far below the grid's interpolation error. A step is bounded by kMaxStepMm in case a vertex sits
// where the gradient vanishes (on a medial surface).
constexpr int kNewtonSteps = 3;
constexpr double kMaxStepMm = 5.0;

// The nearest point of the centreline's polylines to p, and the radius of its nearest point.
struct Nearest {
  Eigen::Vector3d on_line;
  double radius_mm;
};

Nearest nearest_on_centreline(const Centreline& c, const Eigen::Vector3d& p) {
  Nearest out{p, 0.0};
  double best_line = std::numeric_limits<double>::infinity(), best_point = best_line;
  for (const CentrelineBranch& b : c.branches)
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      const Eigen::Vector3d& a = b.points[i].position_mm;
      const double dp = (p - a).squaredNorm();
      if (dp < best_point) {
        best_point = dp;
        out.radius_mm = b.points[i].radius_mm;
      }
      Eigen::Vector3d q = a;
      if (i + 1 < b.points.size()) {
        const Eigen::Vector3d ab = b.points[i + 1].position_mm - a;
        const double len2 = ab.squaredNorm();
        if (len2 > 0.0) q = a + std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) * ab;
      }
      const double dl = (p - q).squaredNorm();
      if (dl < best_line) {
        best_line = dl;
        out.on_line = q;
      }
    }
  return out;
}

}  // namespace

WallPose wall_pose(const ChainTrajectory& t, std::size_t sample) {
  WallPose w;
  w.time_s = t.time_s[sample];
  if (!t.moving_wall()) return w;
  w.offset_mm = Eigen::Vector3d(t.wall_offset_mm[3 * sample], t.wall_offset_mm[3 * sample + 1],
                                t.wall_offset_mm[3 * sample + 2]);
  w.radius_scale = t.wall_radius_scale[sample];
  return w;
}

DuctDeformation::DuctDeformation(const SurfaceMesh& imaged, const Centreline& centreline, const DuctMotion* motion,
                                 std::string_view where)
    : imaged_(imaged), motion_(motion) {
  if (centreline.point_count() == 0) fail(where, "branches", "the centreline has no point: no local radius");
  pulse_direction_.resize(imaged.vertices.size());
  for (std::size_t v = 0; v < imaged.vertices.size(); ++v) {
    const Eigen::Vector3d& p = imaged.vertices[v];
    const Nearest n = nearest_on_centreline(centreline, p);
    radius_max_mm_ = std::max(radius_max_mm_, n.radius_mm);
    const Eigen::Vector3d d = p - n.on_line;
    const double len = std::max(d.norm(), 0.5 * n.radius_mm);
    pulse_direction_[v] = len > 0.0 ? Eigen::Vector3d(n.radius_mm / len * d) : Eigen::Vector3d::Zero();
  }
}

bool DuctDeformation::deforms(const WallPose& pose) const {
  return pose.radius_scale != 0.0 || (motion_ && motion_->grid_sequence);
}

void DuctDeformation::vertices(const WallPose& pose, std::vector<Eigen::Vector3d>& out) const {
  const std::size_t n = imaged_.vertices.size();
  out.resize(n);
  const double s = pose.radius_scale;
  for (std::size_t v = 0; v < n; ++v) out[v] = imaged_.vertices[v] + s * pulse_direction_[v];
  if (!motion_ || !motion_->grid_sequence) return;
  const GridSequenceMotion& seq = *motion_->grid_sequence;
  const GridSequenceMotion::Bracket b = seq.bracket(pose.time_s);
  const DistanceGrid& gi = seq.grids[b.i];
  const DistanceGrid& gj = seq.grids[b.j];
  for (Eigen::Vector3d& p : out)
    for (int k = 0; k < kNewtonSteps; ++k) {
      const DistanceSample a = gi.sample(p, GridInterpolation::Trilinear);
      double phi = a.distance_mm;
      Eigen::Vector3d g = a.gradient;
      if (b.w != 0.0) {
        const DistanceSample c = gj.sample(p, GridInterpolation::Trilinear);
        phi = (1.0 - b.w) * phi + b.w * c.distance_mm;
        g = (1.0 - b.w) * g + b.w * c.gradient;
      }
      const double g2 = g.squaredNorm();
      if (!(g2 > 1e-12)) break;
      Eigen::Vector3d step = phi / g2 * g;
      const double len = step.norm();
      if (len > kMaxStepMm) step *= kMaxStepMm / len;
      p -= step;
    }
}

SurfaceMesh moved_mesh(const SurfaceMesh& imaged, const DuctDeformation& deformation, const WallPose& pose) {
  SurfaceMesh m = imaged;
  if (deformation.deforms(pose)) deformation.vertices(pose, m.vertices);
  for (Eigen::Vector3d& v : m.vertices) v += pose.offset_mm;
  return m;
}

Eigen::AlignedBox3d moving_duct_box(const SurfaceMesh& imaged, const DuctDeformation& deformation,
                                    const ChainTrajectory& trajectory) {
  Eigen::AlignedBox3d still;
  for (const Eigen::Vector3d& v : imaged.vertices) still.extend(v);
  if (!trajectory.moving_wall()) return still;
  double max_scale = 0.0;
  Eigen::AlignedBox3d box = still;
  for (std::size_t i = 0; i < trajectory.samples(); ++i) {
    const WallPose w = wall_pose(trajectory, i);
    max_scale = std::max(max_scale, std::abs(w.radius_scale));
    box.extend(still.min() + w.offset_mm);
    box.extend(still.max() + w.offset_mm);
  }
  const double reach = deformation.pulsation_reach_mm(max_scale);
  box.min().array() -= reach;
  box.max().array() += reach;
  return box;
}

}  // namespace endoproto::render
