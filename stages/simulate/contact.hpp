// Penalty contact between the chain and the duct wall through the signed distance grid, as the
// paper does: interaction points on each link's surface sample the grid; a point that has left
// the lumen by depth delta = phi(p) > 0 feels a force back along -grad(phi):
//   Kelvin-Voigt   f_n = max(0, k delta + c delta_dot)                       (the paper's model)
//   Hunt-Crossley  f_n = max(0, k delta^p (1 + 1.5 alpha delta_dot))         (smooth at impact)
// with delta_dot = grad(phi) . v_p, never pulling; and regularised Coulomb friction
//   f_t = -mu f_n v_t / sqrt(|v_t|^2 + eps^2).
// The grid is in LPS millimetres; the solver works in metres: world_m = world_mm / 1000.
#pragma once

#include <limits>
#include <vector>

#include "formats/distance_grid.hpp"
#include "stages/simulate/chain_data.hpp"
#include "stages/simulate/moving_wall.hpp"

namespace endoproto::sim {

enum class ContactLaw { KelvinVoigt, HuntCrossley };

struct ContactParams {
  ContactLaw law = ContactLaw::KelvinVoigt;
  double stiffness_N_m = 500.0;        // k, per interaction point (Hunt-Crossley: N/m^p)
  double damping_Ns_m = 0.5;           // c, per interaction point (Kelvin-Voigt)
  double hunt_crossley_exponent = 1.5; // p
  double hunt_crossley_alpha_s_m = 0.2;
  double friction_coefficient = 0.1;   // mu
  double friction_regularisation_m_s = 1e-3;  // eps
  // Narrow phase interpolant: CatmullRom (C1 force field, the default) or Trilinear (about
  // three times cheaper per sample, force direction piecewise constant per cell).
  GridInterpolation interpolation = GridInterpolation::CatmullRom;
  // Broad phase: a ring of points (same body, same local z, radius rho from the link axis) is
  // skipped, one trilinear sample at its centre c instead of one per point, when
  //   phi(c) < -(rho + broad_phase_margin_mm),
  // which proves every point of the ring inside the lumen because a distance is 1-Lipschitz;
  // a whole link is skipped the same way from its centre with rho = L/2 + r. The margin covers
  // the difference between the two interpolants and the true distance, which vanishes where the
  // field is linear at the voxel scale (a wall whose curvature radius is many voxels). Behind
  // the entry plane, rings and links are tested against the introducer's bore instead, which
  // needs no sample.
  bool broad_phase = true;
  double broad_phase_margin_mm = 0.5;
  // The duct entry (world, m) and the insertion direction (unit, world). Points behind the entry
  // plane, (p - entry_point) . entry_direction < 0, are still in the introducer outside the
  // patient: a straight rigid tube along the entry axis, of bore radius introducer_radius_m,
  // that keeps the proximal chain from buckling under the drive's push. Its wall acts on them by
  // the same law as the duct's, with delta = (distance from the axis) - introducer_radius_m and
  // the normal radial; an infinite radius leaves them free. A zero direction disables the test
  // (every point samples the grid).
  Vec3 entry_point_m = Vec3::Zero();
  Vec3 entry_direction = Vec3::Zero();
  double introducer_radius_m = std::numeric_limits<double>::infinity();
};

// Signed distance of a world point (m) past the entry plane along the insertion direction:
// negative in the introducer.
inline double past_entry_m(const ContactParams& params, const Vec3& world_m) {
  return (world_m - params.entry_point_m).dot(params.entry_direction);
}

struct InteractionPoint {
  int body;     // 1..N
  Vec3 local_m; // position in the body frame
};

// Rings of points on every link's cylindrical surface, at z = L (j + 1/2) / rings, with
// `per_ring` points each, rings staggered by half a spacing; plus the head's distal rim and
// tip centre, which meet the wall first when the chain advances.
std::vector<InteractionPoint> make_interaction_points(const ChainModel& model, int rings_per_link,
                                                      int points_per_ring);

struct ContactSummary {
  double total_normal_force_N = 0.0;
  double max_normal_force_N = 0.0;      // largest single-point normal force
  double max_penetration_m = 0.0;       // deepest delta over all points (0 when none)
  int max_penetration_body = -1;
  int active_points = 0;
  std::vector<double> body_normal_force_N;  // per body (N + 1), sum of point normal forces
  // Per body (N + 1), sum of the point normal forces as vectors in the body frame, pointing out
  // of the lumen (from the link into the wall): what a force sensor on the link reads.
  std::vector<Vec3> body_normal_force_local_N;
  long grid_samples = 0;  // samples taken by the last call (broad and narrow phase)
  // A lower bound (m) on how far any interaction point may move before it can touch the duct's
  // wall or the introducer's: the smallest slack of the broad phase's proofs; 0 when a point
  // went to the narrow phase (or without the broad phase), infinity without points.
  double clearance_m = 0.0;
  // The introducer's share, kept apart from the figures above, which are the duct wall's (what
  // the patient feels and the sensors read): sum of its normal forces and its deepest delta.
  double introducer_normal_force_N = 0.0;
  double introducer_max_penetration_m = 0.0;
  int introducer_max_penetration_body = -1;
};

// Broad-phase memory across calls, one per simulation: for each link sphere and ring sphere,
// the centre where one sample last proved it clear and the slack it had then,
// -(phi(c) + rho + margin). A later call skips the sample while the centre has moved less than
// half that slack: the true distance is 1-Lipschitz, so the proof still holds with the same
// margin, and renewing it at half its slack keeps the clearance it reports (clearance_m) of
// the order of the true distance. The forces are those of the uncached broad phase; only the
// samples taken differ.
struct ContactCache {
  std::vector<Vec3> centre_m;   // world, m
  std::vector<double> slack_m;  // <= 0: nothing proved
};

// A moving duct at one time: the field, its broad-phase bound and the wall's velocity come from
// `wall` at `state` in place of the grid's; the depth rate and the friction use the point's
// velocity relative to the wall, and the broad phase's proofs (and their cache) are kept in the
// displaced duct's frame (p - state.offset_mm), where its bound does not move.
struct WallAtTime {
  const MovingWall* wall;
  MovingWall::State state;
};

// Adds each point's contact force to data.f_ext (body frames) and fills `summary`. Needs
// forward_kinematics for world poses and body velocities. Allocates nothing once
// summary.body_normal_force_N has its size. Points of one ring must be consecutive (as
// make_interaction_points lays them out) for the broad phase to group them.
// With a cache (sized on its first use), the broad phase reuses earlier proofs. With a moving
// wall, `grid` is unused but for the sizes.
void accumulate_contact_forces(const ChainModel& model, ChainData& data, const DistanceGrid& grid,
                               const std::vector<InteractionPoint>& points,
                               const ContactParams& params, ContactSummary& summary,
                               ContactCache* cache = nullptr, const WallAtTime* wall = nullptr);

}  // namespace endoproto::sim
