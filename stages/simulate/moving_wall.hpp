// MovingWall: the duct's signed distance field at any time of a run, from a DuctMotion
// (formats/duct_motion.hpp) over the imaged grid (LPS mm, negative in the lumen), and the wall's
// velocity there, for the penalty contact (contact.hpp), which takes the depth from the field at
// the step's time and the depth rate and friction from the point's velocity relative to the wall.
//   breathing   phi(p, t) = phi_0(p - o(t)), the wall's velocity o'(t) everywhere;
//   pulsation   phi(p, t) = phi_0(q) - s(t) R(q), q = p - o(t), R the local radius (the radius of
//               the centreline's point nearest q, precomputed on the grid's voxels near the wall
//               and interpolated trilinearly); the gradient is phi_0's (R's own slope, small
//               where the radius changes slowly along the duct, is left out), the wall moving
//               along it at s'(t) R(q) outwards;
//   sequence    phi(p, t) = (1 - w) phi_i(q) + w phi_j(q) between the bracketing frames, the wall
//               moving along the normal at -dphi/dt / |grad phi|.
// Broad phase: a time-independent upper bound of the interpolated field (trilinear), taken at q
// so that the contact's proofs and their cache hold in the breathing duct's own frame; for
// pulsation phi_0 + fraction * R on the voxels (R as above, R_max deep in the lumen), for a sequence the voxelwise maximum of its frames (the
// trilinear interpolant of a maximum bounds every frame's, and a blend of frames each proved
// clear is clear).
#pragma once

#include <Eigen/Core>
#include <string_view>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"
#include "formats/duct_motion.hpp"

namespace endoproto::sim {

class MovingWall {
 public:
  // `imaged` is the grid the run was given (and its centreline, for the local radius of a
  // pulsation); both must outlive the wall, as must `motion`'s grids.
  MovingWall(const DuctMotion& motion, const DistanceGrid& imaged, const Centreline& centreline);

  // The imaged duct's entry (the introducer's end, LPS mm, and the unit insertion direction):
  // behind its plane the duct is taken as its entry's cross-section extruded back along the axis
  // (a point there reads the field at its projection onto the plane). A duct displaced along its
  // axis then brings the straight lumen that the introducer holds, not the cap that closes the
  // duct at the scan's border. The projection onto a half-space is 1-Lipschitz, so the broad
  // phase's proofs hold. Without it, the field is the grid's everywhere.
  void set_entry(const Eigen::Vector3d& entry_point_mm, const Eigen::Vector3d& tangent);

  struct State {
    double time_s = 0.0;
    Eigen::Vector3d offset_mm = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
    double scale = 0.0, scale_rate_per_s = 0.0;  // pulsation's s(t), s'(t)
    GridSequenceMotion::Bracket bracket;
  };
  State at(double t_s) const;

  struct Sample {
    double distance_mm;
    Eigen::Vector3d gradient;         // of the distance, LPS, 1/mm-scaled as DistanceSample's
    Eigen::Vector3d wall_velocity_mm_s;
  };
  Sample sample(const State& s, const Eigen::Vector3d& p_mm, GridInterpolation interpolation) const {
    return sample_at(s, locate(s, p_mm), interpolation);
  }
  // Where p lies in the imaged duct (imaged_point) and whether behind the entry plane: found once
  // per point, for its broad-phase bound and its sample (a breathing duct's whole cost per point
  // is then this subtraction, and the entry plane's test).
  struct Located {
    Eigen::Vector3d q;
    bool extruded;
  };
  Located locate(const State& s, const Eigen::Vector3d& p_mm) const {
    Located at{p_mm - s.offset_mm, false};
    if (has_entry_) {
      const double behind = (at.q - entry_point_mm_).dot(entry_tangent_);
      if (behind < 0.0) {
        at.q -= behind * entry_tangent_;
        at.extruded = true;
      }
    }
    return at;
  }
  Sample sample_at(const State& s, const Located& at, GridInterpolation interpolation) const {
    Sample out = field_sample(s, at.q, interpolation);
    // Behind the entry plane the field is constant along the axis: its gradient loses that part.
    if (at.extruded) out.gradient -= out.gradient.dot(entry_tangent_) * entry_tangent_;
    return out;
  }
  double broad_distance_at_mm(const Located& at) const {
    return broad_->distance(at.q, GridInterpolation::Trilinear);
  }
  // An upper bound of the trilinear field at p at any time, p taken in the duct's displaced frame
  // (p - s.offset_mm).
  double broad_distance_mm(const State& s, const Eigen::Vector3d& p_mm) const {
    return broad_distance_at_mm(locate(s, p_mm));
  }
  // Where p (LPS mm) lies in the imaged duct at s: displaced back by the offset, then projected
  // onto the entry plane when behind it.
  Eigen::Vector3d imaged_point(const State& s, const Eigen::Vector3d& p_mm) const { return locate(s, p_mm).q; }

  // A bound of the wall's speed at any time (mm/s), for the quiet steps' clearance.
  double max_speed_mm_s() const { return max_speed_mm_s_; }
  // The wall's largest displacement from the imaged duct and its largest speed at s (mm, mm/s):
  // breathing's |o| and |o'|, plus pulsation's |s| R_max and |s'| R_max, or a sequence's largest
  // distance of its frames' walls from the imaged grid's (blended between the bracketing frames)
  // and the largest change of the field near the wall between them per second.
  double displacement_mm(const State& s) const;
  double speed_mm_s(const State& s) const;

  const DuctMotion& motion() const { return motion_; }

 private:
  Sample field_sample(const State& s, const Eigen::Vector3d& q_mm, GridInterpolation interpolation) const;
  bool has_entry_ = false;
  Eigen::Vector3d entry_point_mm_ = Eigen::Vector3d::Zero(), entry_tangent_ = Eigen::Vector3d::UnitZ();
  const DuctMotion& motion_;
  const DistanceGrid& imaged_;
  DistanceGrid radius_;     // pulsation: R on the imaged grid's voxels (mm)
  DistanceGrid envelope_;   // the broad phase's bound: a sequence's voxelwise maximum of its
                            // frames, a pulsation's phi_0 + fraction R
  const DistanceGrid* broad_ = nullptr;
  double radius_max_mm_ = 0.0;
  double max_speed_mm_s_ = 0.0;
  std::vector<double> frame_displacement_mm_;  // sequence, per frame
  std::vector<double> frame_speed_mm_s_;       // sequence, per frame to the next
};

// The run's entry must stay passable: the duct's entry (the introducer's end, where the lumen
// clears the chain; the centreline's source itself lies on the cap of an opening at the scan's
// border) inside the moving lumen at every time of [0, duration_s] (sampled at a 64th of the
// shortest period, and at the sequence's frames). Throws FormatError(motion.where, <the
// motion's fields>, ...) otherwise.
void check_entry_stays_in_lumen(const MovingWall& wall, const Eigen::Vector3d& entry_mm, double duration_s);

}  // namespace endoproto::sim
