// Kinematic progression of a pin-jointed chain along a trajectory: the paper's level-1 evaluation
// (section 2.3.4), without dynamics or contact. Frames: LPS, mm.
// Chain: links 1..N from base to head, joint i turning about x (odd i) or y (even i) of link
// i-1's frame within +-limit, z along each link. The base is an insertion carriage at the source
// aligned with the duct's entry axis t0 (Trajectory::entry_axis): at depth d link 1's proximal end
// is at source + (d - L) t0, and links not yet through the source lie on that line.
// Placement at depth d, base to head (follow the leader): each link past the source aims from its
// proximal joint at the first trajectory point ahead at distance L_j; the joint angle is that
// direction's projection on the joint's plane, clamped; the trajectory is extended past its end.
// Progression: depths h, 2h, ... up to L, h = target arc / (progression_steps * samples_per_step),
// stopping once the head reaches the target; the reached index is the last point whose arc does
// not exceed the head's projection.
// Gap: at each placement, the largest distance to the trajectory of the joints and link
// midpoints past the source (the max, as the paper reports a maximum distance). dist: the sum
// over progression steps of each step's mean gap, so a constant gap g gives progression_steps * g
// whatever the duct's length. mean_gap_mm and max_gap_mm are reported too.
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
