// The duct's wall as it moved during a simulated run (stages/simulate/moving_wall.hpp), for the
// renderer: where the imaged wall mesh (LPS mm) stood at a trajectory sample's time.
//   breathing   a rigid displacement o(t) (the trajectory's wall_d*_mm columns): exact, and free,
//               as the camera (or the chain) displaced by -o(t) in the still mesh;
//   pulsation   the lumen's radius R (1 + s(t)) (the wall_radius_scale column): every vertex moves
//               by s R along the direction from the centreline's nearest point (R the radius of
//               the nearest centreline point, as MovingWall's local radius), where the simulator's
//               wall phi_0 - s R stands for a tube; within R / 2 of the centreline (a cap's
//               middle) the move shrinks linearly to nothing, so that the caps stay closed;
//   sequence    the distance grids of a duct-motion specification blended at the sample's time:
//               every vertex of the imaged mesh is moved onto the blend's zero level by Newton
//               steps along its gradient (v <- v - phi(v) grad / |grad|^2), so the wall stands where
//               the contact saw it, the mesh keeps its topology and the ray-casting structure is
//               refitted, not rebuilt. (A per-frame isosurface would rebuild it and change the
//               triangles from frame to frame; meshes per phase would need inputs of their own and
//               cannot be blended between phases.) Valid while the phases' walls lie within the
//               grids' extent of the imaged one, as the phases of one duct do.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string_view>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/duct_motion.hpp"
#include "formats/mesh.hpp"
#include "formats/trajectory.hpp"

namespace endoproto::render {

// The wall at one sample: its rigid offset (LPS mm), its pulsation scale s and its time (s).
struct WallPose {
  Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
  double radius_scale = 0.0;
  double time_s = 0.0;
};
// The still duct's pose (zero) for a trajectory without wall columns.
WallPose wall_pose(const ChainTrajectory& trajectory, std::size_t sample);

// The imaged mesh's vertices at a wall pose, without its rigid offset (the duct's own frame):
// the pulsation's radial moves and a grid sequence's projection. Holds references to `imaged`
// and `motion` (which must outlive it).
class DuctDeformation {
 public:
  // `motion` may be null (pulsation from the trajectory's column alone). Throws
  // FormatError(where, ...) for a centreline without points.
  DuctDeformation(const SurfaceMesh& imaged, const Centreline& centreline, const DuctMotion* motion,
                  std::string_view where = "centreline");
  DuctDeformation(SurfaceMesh&&, const Centreline&, const DuctMotion*, std::string_view = {}) = delete;

  // Whether the vertices move at this pose (a pulsation scale != 0, or a sequence).
  bool deforms(const WallPose& pose) const;
  // The vertices at `pose` (its offset left out), into `out` (resized).
  void vertices(const WallPose& pose, std::vector<Eigen::Vector3d>& out) const;
  // The largest distance of a vertex from the imaged one at any pose whose |s| <= max_scale
  // (a sequence's projections not included), mm: max_scale times the largest R.
  double pulsation_reach_mm(double max_scale) const { return max_scale * radius_max_mm_; }

 private:
  const SurfaceMesh& imaged_;
  const DuctMotion* motion_;
  std::vector<Eigen::Vector3d> pulse_direction_;  // per vertex: R (v - c) / max(|v - c|, R / 2)
  double radius_max_mm_ = 0.0;
};

// The imaged mesh as it stood at `pose`: deformed, then displaced by the offset (for the
// overview pictures, which show the duct where it was).
SurfaceMesh moved_mesh(const SurfaceMesh& imaged, const DuctDeformation& deformation, const WallPose& pose);

// The box of the duct over every sample of the trajectory: the imaged mesh's box displaced by
// each offset, widened by the largest pulsation reach (the framing of the overview, which must
// not depend on the times shown). The imaged box itself without wall columns.
Eigen::AlignedBox3d moving_duct_box(const SurfaceMesh& imaged, const DuctDeformation& deformation,
                                    const ChainTrajectory& trajectory);

}  // namespace endoproto::render
