// A live navigation session: the chain pushed into a duct as a duct run sets it up
// (stages/simulate/duct_run.hpp: duct_entry, place_at_entry, the introducer), driven by commands
// (command.hpp) that arrive while it runs, in fixed steps of the implicit integrator so that a
// step is the unit of time and a replay of the logged commands at their step indices is exact.
//
// - Base: driven at the speed of the last Push (BaseDrive::Speed, ramped with the half-cosine over
//   insertion_ramp_s from the current speed), 0 at the start. A new Push clears a stall (a drive
//   force beyond the design's max_insertion_force_N ramps the speed to 0, see simulator.hpp).
// - Insertion bounds: [0, max_insertion_mm()], the smaller of the chain's length and the duct's
//   longest path from the source. Moving towards a bound, the speed is ramped to 0 once the
//   ramp's stopping distance and a step's travel (|v| (insertion_ramp_s / 2 + dt)) reach it, so
//   the base stops at the bound or just short of it (within two steps' travel, 2 |v| dt: 0.02 mm
//   at 20 mm/s, in the tests) and is held there. A new Push re-arms the check: one further out
//   moves the base by at most that again before it stops.
// - Controllers, switched live (orders refreshed every control_period_s):
//   Passive  no power at all;
//   Follow   follow_orders on the path to the target if one is given, else the farthest path;
//   Agents   AgentsController on the sensed contact forces, joints in the introducer undriven;
//   Manual   the head's joints (the last joint about x, the last about y) get orders that move towards
//            bend * limit at most bend_rate_per_s limits per second; the other joints follow the
//            path the head's tip traced (follow-the-leader): the tip's position is recorded at
//            every 0.5 mm of insertion, so that the path's arc is the insertion at which the tip
//            was there, and follow_orders runs on it; pulling back drops the path beyond the
//            insertion, so pushing again traces a new one. Switching to Manual starts the head's
//            orders from the joints' angles. A Bend is kept under the other controllers and
//            steers once Manual is chosen.
// - Pause: advance does nothing until Resume (time stands still). Reset: back to the initial
//   state at time 0, step 0, standing, controller Passive, bend 0, not paused, error cleared;
//   the trajectory restarts (an observer sees the Reset before it takes effect, with the ended
//   segment's trajectory); the log keeps every command.
// - Divergence (SimulationError) is caught: snapshot().error holds its message and the session
//   stands still until Reset; a command other than Reset is logged (and its seq echoed) but
//   changes nothing.
// - Trajectory samples as duct runs take them: after step 1, then every sample_period_s.
// Not thread-safe: one thread applies, advances and reads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid.hpp"
#include "formats/duct_motion.hpp"
#include "formats/trajectory.hpp"
#include "stages/simulate/live_command.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/model_from_design.hpp"

namespace endoproto::nav {

struct SessionInputs {  // the pointed-to objects must outlive the Session
  const DistanceGrid* grid = nullptr;
  const Centreline* centreline = nullptr;
  ChainDesign design;
  const DuctMotion* motion = nullptr;        // optional moving duct
  std::optional<Eigen::Vector3d> target_mm;  // LPS
  double target_radius_mm = 2.0;
  std::string where = "centreline";          // names the centreline in errors
};

struct LinkState {
  Eigen::Vector3d proximal_mm, distal_mm;  // LPS: the joint at its proximal end, its distal face's centre
  double force_N = 0.0;                    // normal contact force on the link
};

struct Snapshot {
  double time_s = 0.0;
  long step = 0;
  double insertion_mm = 0.0;
  double speed_mm_s = 0.0;  // the base's actual speed
  NavController controller = NavController::Passive;
  bool paused = false;
  std::vector<LinkState> links;  // base first
  Eigen::Vector3d head_tip_mm = Eigen::Vector3d::Zero();     // camera pose, render::head_pose's
  Eigen::Matrix3d head_axes = Eigen::Matrix3d::Identity();   // columns: head x, y, z (view)
  double total_force_N = 0.0, max_link_force_N = 0.0, sma_energy_J = 0.0, max_penetration_mm = 0.0;
  std::optional<double> target_distance_mm;  // head's tip to the target point, mm
  bool target_reached = false;               // tip within target_radius_mm
  bool warning = false;                      // max_link_force_N > warn_force_N
  Eigen::Vector3d wall_offset_mm = Eigen::Vector3d::Zero();  // moving duct at time_s
  double radius_scale = 1.0;                                 // its lumen's radius factor 1 + s
  std::uint64_t last_seq = 0;  // seq of the last command applied
  std::string error;           // non-empty once the simulation diverged
};

class Session;

// Sees every command before it takes effect, and the session after every advance.
class SessionObserver {
 public:
  virtual ~SessionObserver() = default;
  virtual void on_command(const Session& session, const LoggedCommand& command) = 0;
  virtual void on_advanced(const Session& /*session*/) {}
};

class Session {
 public:
  // Throws FormatError as duct runs do (centreline out of the lumen, duct narrower than the chain,
  // a design that fails validation, a target outside the lumen) and on invalid options.
  Session(const SessionInputs& inputs, const SessionOptions& options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Logs the command with the current step index and time, then applies it: it takes effect at
  // the start of the next step (a Reset at once).
  void apply(const Command& command);
  // Fixed steps of dt until time_s() >= time_s (finite, else std::invalid_argument); paused or
  // diverged: does nothing.
  void advance_to(double time_s);
  void advance_steps(long n);  // the same by a count (replay, tests)

  double time_s() const;
  long step() const;  // steps since the last Reset
  double dt_s() const;
  double max_insertion_mm() const;
  bool paused() const;
  NavController controller() const;
  const std::string& error() const;
  Snapshot snapshot() const;
  // Samples since the last Reset (see the top of this file).
  const ChainTrajectory& trajectory() const;
  // Every command applied since construction, with its step index (since the Reset before it).
  const std::vector<LoggedCommand>& log() const;

  const SessionInputs& inputs() const;
  const SessionOptions& options() const;
  const ChainDesign& design() const;
  const sim::SimulationModel& model() const;  // placed at the entry (trajectory_joint_points_mm)
  const sim::DuctEntry& entry() const;

  void set_observer(SessionObserver* observer);  // null: none; must outlive its attachment

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace endoproto::nav
