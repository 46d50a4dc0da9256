// A live session: the chain pushed into a duct as a duct run sets it up (duct_run.hpp: entry,
// introducer), driven by commands (live_command.hpp) as they arrive, in fixed steps of the
// implicit integrator, so that a replay of the logged commands at their step indices is exact.
// - Push sets the base's speed (BaseDrive::Speed, ramped; 0 at the start), negative pulls; the
//   insertion stays in [0, max_insertion_mm()] (the chain's length or the duct's longest path
//   from the source, the smaller), the speed ramped to 0 as it nears a bound. A Push clears a
//   stall.
// - Controllers switch live: Passive, Follow (to the target, else the farthest path), Agents (as
//   duct runs), Manual: Bend moves the orders of the head's last two joints (about x and y)
//   towards bend * limit at bend_rate_per_s; the joints behind follow the path the tip traced
//   (recorded every 0.5 mm of insertion, cut back when pulled); the head's orders start from its
//   joints' angles.
// - Pause stops time until Resume; Reset returns to time 0, standing, Passive; the trajectory
//   restarts (trajectory samples as duct runs take them). A divergence is kept in snapshot().error and the session stands still until Reset.
// Units: mm, s, N, rad; frame LPS. Not thread-safe: one thread applies, advances and reads.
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
