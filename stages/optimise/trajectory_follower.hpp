// Kinematic progression of a pin-jointed chain along a trajectory: the level-1 evaluation of the
// paper (section 2.3.4), where the endoscope is pushed in step by step and its joints take the
// angles that keep its links closest to the trajectory, without dynamics or contact.
//
// The chain (formats/chain_design.hpp, MODELS.md): links 1..N from the base to the head; joint i
// between link i-1 and link i turns about x of link i-1's frame for odd i and y for even i
// (joint 1 about x of the base frame), within +-limit. Link frames have z along the link.
//
// The base: an insertion carriage fixed at the source, aligned with t0, the duct's axis there
// (Trajectory::entry_axis, as the simulator's entry; the first segment for a bare polyline):
// the chain slides through it, so at insertion depth d the proximal end of link 1 is
// at source + (d - L) t0 (L the chain's length) and the links not yet through the source lie
// straight on that entry line. The base frame's x is the LPS axis most orthogonal to t0, made
// orthogonal to it (the chain's roll at insertion is fixed, not optimised).
//
// Placement at depth d, base to head (a follow-the-leader rule that respects the kinematics):
// for each link whose distal end is past the source, the desired direction points from its
// proximal joint p to q, the first point of the trajectory ahead (from the previous link's q)
// at distance L_j from p; the joint angle is that direction's projection on the joint's plane of
// motion, theta = atan2(w . (a x z), w . z) for axis a, clamped to the limit; the link is then
// placed rigidly and the next joint sits at its distal end. When p is already farther than L_j
// from the trajectory point it followed, it aims at the point L_j further along the arc. The
// trajectory is extended beyond its end along its last segment, so a head passing the end still
// has somewhere to aim.
//
// Progression: the chain is placed at depths d = h, 2 h, ... up to L (the chain fully inserted),
// h = target arc / (progression_steps * samples_per_step), stopping as soon as the head has
// reached the target. The head's progress is its projection on the trajectory near the
// point it aimed at; the reached index is the highest trajectory point whose arc length does not
// exceed the projection's, saturated at the target index.
//
// Gap measure: at each placement, the largest distance to the trajectory polyline over the
// chain's points past the source, namely each link's distal joint and its midpoint (a link's
// midpoint is where a straight link cuts a bend farthest from the curve: the sagitta). The max,
// not the mean, because what the paper reports of its result is the maximum link-to-trajectory
// distance (5 mm), and a mean lets a long link swing several mm off the curve while it passes a
// bend as long as the others follow closely. The mean over every placement and point is
// reported as mean_gap_mm, the max as max_gap_mm.
//
// dist, the paper's "sum of the gaps during progress": the sum over progression steps of the
// step's gap, a progression step being 1/progression_steps of the target's arc length (default
// 10 steps to the target), and a step's gap the mean of the gap over samples_per_step placements
// equally spaced within the step (default 10: the chain is placed every 1/100 of the target's
// arc, 0.78 mm on the aorta). Steps relative to the target make dist independent of the duct's
// length (a chain whose gap is g all the way has dist = progression_steps * g), so one k suits a
// short and a long duct; a final partial step counts in proportion.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "stages/optimise/polyline_distance.hpp"
#include "stages/optimise/trajectory.hpp"

namespace endoproto {

struct FollowSettings {
  int progression_steps = 10;     // >= 1: steps of the paper's sum from the source to the target
  int samples_per_step = 10;      // >= 1: placements per step
  double joint_limit_deg = 30.0;  // in (0, 180]: the design's joints.limit_deg
};

struct FollowResult {
  int reached_index = 0;        // highest trajectory point index reached by the head, <= target
  bool reached_target = false;  // reached_index == target_index
  double dist = 0.0;            // sum over progression steps of the gap, mm
  double sample_step_mm = 0.0;  // insertion between placements
  double max_gap_mm = 0.0;      // largest gap of any point at any step
  double mean_gap_mm = 0.0;     // mean gap over every point of every step
  int steps = 0;
  double insertion_mm = 0.0;    // depth at the last step
};

// The chain at one insertion depth.
struct ChainPose {
  std::vector<Eigen::Vector3d> joints_mm;  // N+1 points: proximal end of links 1..N, then the head
  std::vector<double> angles_rad;          // N joint angles
  std::vector<Eigen::Matrix3d> frames;     // N link frames (columns x, y, z), LPS
  double head_arc_mm = 0.0;                // head's projection on the (extended) trajectory
  int head_index = 0;                      // highest point with arc <= head_arc_mm, unsaturated
};

class TrajectoryFollower {
 public:
  // max_chain_length_mm bounds the chains to be followed (the entry line and the extension are
  // that long). cell_mm and band_mm set the distance index (polyline_distance.hpp).
  TrajectoryFollower(Trajectory trajectory, double max_chain_length_mm, double cell_mm = 0.5, double band_mm = 2.0);

  // lengths_mm: 1 or more positive lengths whose sum is at most max_chain_length_mm.
  // mean_gap = false skips the distances that cannot change dist or max_gap_mm (faster, for the
  // optimiser's inner loop) and leaves mean_gap_mm NaN.
  FollowResult follow(std::span<const double> lengths_mm, const FollowSettings& settings, bool mean_gap = true) const;
  ChainPose pose(std::span<const double> lengths_mm, double insertion_mm, const FollowSettings& settings) const;

  const Trajectory& trajectory() const { return trajectory_; }
  const PolylineDistance& distance_index() const { return distance_; }
  const Eigen::Matrix3d& base_frame() const { return base_; }
  double max_chain_length_mm() const { return max_length_; }

 private:
  struct Place;  // a point on the extended polyline: segment and parameter
  template <class Visit>
  double place_chain(std::span<const double> lengths, double base_u, double limit_rad, bool want_angles,
                     Visit&& visit) const;
  Place exit_sphere(const Eigen::Vector3d& p, double length, Place from) const;
  Place at_arc(double u, int hint_segment) const;
  Eigen::Vector3d point(const Place& at) const;
  double arc(const Place& at) const;
  double project_head(const Eigen::Vector3d& head, const Place& near, double reach) const;
  int index_at_arc(double u) const;

  Trajectory trajectory_;
  double max_length_;
  PolylineDistance distance_;
  std::vector<Eigen::Vector3d> x_;  // extended polyline: entry point, trajectory points, end point
  std::vector<double> u_;           // arc along x_, 0 at the source
  Eigen::Matrix3d base_;
  Eigen::Vector3d t0_;
};

}  // namespace endoproto
