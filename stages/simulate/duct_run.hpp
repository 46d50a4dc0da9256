// A run of the chain pushed into a duct: the distance grid (LPS mm) and its centreline place the
// entry; the chain starts outside the patient with its head at the centreline's source, aligned
// with the duct's axis there (branch_start_axis), and is pushed in along it. Points still behind the
// entry plane are in the introducer, a straight rigid tube on the entry axis whose bore clears
// the chain by kIntroducerClearanceMm: its wall, not the grid's, holds them (the proximal chain,
// free, would buckle under any push above its joints' stiffness over a link length). The base
// frame is the project frame in metres (world_m = LPS_mm / 1000). Gravity is off unless given
// (the patient's orientation on the table is not part of the grid).
#pragma once

#include <limits>
#include <optional>
#include <string>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"
#include "formats/trajectory.hpp"
#include "stages/simulate/follow.hpp"
#include "stages/simulate/simulator.hpp"

namespace endoproto::sim {

struct DuctEntry {
  Eigen::Vector3d source_mm;  // LPS
  Eigen::Vector3d tangent;    // unit, into the duct
  double longest_path_mm = 0.0;  // largest arc length from the source
  // Arc length from the source over which the tangent is fitted (branch_start_span_mm); follow's
  // path is blended onto the entry line over it (blend_path_start). Zero: no blend.
  double start_span_mm = 0.0;
  // How far past the source (along the tangent) the introducer reaches: points nearer the
  // source than this feel the introducer's wall, not the grid's. At an opening the source lies on the cap that closes the
  // duct at the volume's border, so a head starting there would sit in the cap; the introducer
  // ends where the centreline first clears the cap and wall by the link radius plus
  // kEntryClearanceMarginMm. Zero when the source itself clears.
  double introducer_depth_mm = 0.0;
};

inline constexpr double kEntryClearanceMarginMm = 0.5;
// Within this distance (mm) of a target's ball a duct run steps by dt, so that it stops within
// a step of dt of reaching it, as at a depth.
inline constexpr double kTargetApproachMm = 1.0;
// Radial play of the chain in the introducer's bore, mm: a sliding fit, tight enough that a
// 6 mm link tilts by under 5 degrees in it.
inline constexpr double kIntroducerClearanceMm = 0.25;

// The source point and tangent; checks before any simulation that every centreline point lies
// in the grid's lumen (phi < a quarter of the smallest voxel spacing: the ends at the duct's
// openings lie on its wall) and that the length of chain the run pushes past the entry (the
// whole chain, or less with a depth or a short run: the rest stays in the introducer) fits the
// longest path from the source.
// The introducer depth comes from the branch leaving the source and the chain's radius; a
// branch that never clears it is refused (the duct is narrower than the chain at its entry).
// Throws FormatError(where, field, ...) naming the offending point or quantity.
DuctEntry duct_entry(const Centreline& c, const DistanceGrid& grid, double pushed_length_mm,
                     double link_radius_mm, std::string_view where);

// The introducer depth (see DuctEntry) for a chain of radius link_radius_mm entering at
// entry.source_mm along entry.tangent: the depth of the first point of `branch` (from the
// source) where the grid's distance clears the radius plus kEntryClearanceMarginMm; -1 when no
// point clears it.
double introducer_depth_mm(const CentrelineBranch& branch, const DistanceGrid& grid, const DuctEntry& entry,
                           double link_radius_mm);

// Places the chain's base behind the entry so that the straight chain ends at the source, and
// the contact's entry plane at the introducer's end, with its bore (link radius plus
// kIntroducerClearanceMm).
void place_at_entry(SimulationModel& model, const DuctEntry& entry);

struct DuctRunOptions {
  SimulationOptions sim;           // grid, dt, integrator, base drive filled by the caller
  double duration_s = 10.0;
  std::optional<double> depth_mm;  // stop once the insertion reaches it
  // Or stop once the head's tip (the distal end of link N's axis) comes within
  // target_radius_mm of target_mm (LPS); follow then plans along path_to_point's path.
  std::optional<Eigen::Vector3d> target_mm;
  double target_radius_mm = 0.0;
  double sample_period_s = 0.01;
  // Passive (no power), Follow (orders from follow_orders on the farthest path, or on the path to
  // target_mm) or Agents (orders from AgentsController on the links' sensed contact forces, no
  // knowledge of the duct; the joints still in the introducer are left undriven); orders are
  // refreshed every control_period_s and go through the joint servos.
  ControllerType controller = ControllerType::Passive;
  double control_period_s = 0.005;
};

struct DuctRunResult {
  double simulated_time_s = 0.0;
  long steps = 0;
  double reached_depth_mm = 0.0;
  bool reached_target = false;
  std::optional<double> time_to_target_s;
  // With a target: the smallest distance of the head's tip to it over the run, mm.
  double closest_approach_mm = std::numeric_limits<double>::infinity();
  bool stalled = false;
  double stall_time_s = -1.0;
  double max_contact_force_N = 0.0;   // largest total normal force over the run
  double mean_contact_force_N = 0.0;  // time average of the total normal force
  double contact_impulse_Ns = 0.0;    // time integral of the total normal force
  double max_penetration_mm = 0.0;
  double max_self_overlap_mm = 0.0;  // deepest link-versus-link overlap
  double max_centreline_deviation_mm = 0.0;  // joints inside the duct, at the samples
  double sma_energy_J = 0.0;
  // A moving duct (options.sim.wall): the wall's largest displacement from the imaged duct and
  // its largest speed over the samples (MovingWall::displacement_mm, speed_mm_s); 0 when still.
  double max_wall_displacement_mm = 0.0;
  double max_wall_speed_mm_s = 0.0;
  ChainTrajectory trajectory;
};

DuctRunResult run_in_duct(const SimulationModel& model, const Centreline& centreline,
                          const DuctEntry& entry, const DuctRunOptions& options);

}  // namespace endoproto::sim
