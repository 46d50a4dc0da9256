// The inspection task as the mechanical levels (2 and 3) simulate it: the trajectory from the
// source to the target (stages/optimise/trajectory.hpp), the duct entry at the source, and, for
// level 3, the duct's distance grid. Frames: LPS mm for every point; the simulator's world is
// the same frame in metres.
//
// A run in the duct (run_in_duct of stages/simulate/duct_run.hpp, the code endoproto-simulate
// runs) is given a centreline of one branch made of the trajectory's points, so that the follow
// controller's path (the farthest end of that centreline) is the path to the target even when
// the target is not the duct's farthest end. The chain starts with its head at the source,
// aligned with the duct's axis there (Trajectory::entry_axis; for a bare polyline the axis of its
// first 2 mm, formats' branch_start_axis), and is pushed in at the design's insertion speed
// until the insertion reaches the target's arc length (the head has then advanced that far if it
// followed), or until target arc / speed + settle_s of simulated time have passed (a stalled
// drive).
//
// Measures from the sampled run (every sample_period_s):
//   tracking   the distance to the trajectory polyline of every joint, link midpoint and the
//              head's tip past the entry plane: mean (mean_distance_mm), RMS and max
//              (max_distance_mm) over all samples and points
//   reach      the head's tip at the end of the run projected on the trajectory: reached_index is
//              the highest trajectory point whose arc length does not exceed the projection's,
//              saturated at the target's index (level 1's i); reach_fraction the projection's
//              arc over the target's, at most 1
#pragma once

#include <memory>
#include <string_view>

#include "formats/centreline.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid.hpp"
#include "formats/duct_motion.hpp"
#include "stages/optimise/polyline_distance.hpp"
#include "stages/optimise/trajectory.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/moving_wall.hpp"

namespace endoproto {

struct DuctRunMeasures {
  sim::DuctRunResult run;  // the simulator's own figures (its trajectory included)
  double dt_s = 0.0;
  double depth_mm = 0.0;     // the insertion at which the run stopped, by design
  double duration_s = 0.0;   // the longest it could last
  double mean_distance_mm = 0.0, rms_distance_mm = 0.0, max_distance_mm = 0.0;
  int reached_index = 0;
  double reach_fraction = 0.0;
};

struct DuctRunSettings {
  double settle_s = 0.5;          // simulated time beyond target arc / insertion speed
  double sample_period_s = 0.01;  // the simulator's default
  sim::Integrator integrator = sim::Integrator::RK4;
  // Time step: 0 takes stable_time_step (the simulator's default, which bounds the contact
  // modes as if every interaction point of the lightest link touched at once); a positive value
  // is used as it is with contact, but never above the stable step without contact (joint,
  // stop and SMA spring modes), so that only the contact bound is relaxed.
  double dt_s = 0.0;
};

class MechanicalTask {
 public:
  // `grid` (may be null: no contact) must outlive the task. Throws FormatError(where, ...) when
  // the grid is given and a trajectory point up to the target lies outside its lumen.
  MechanicalTask(Trajectory trajectory, const DistanceGrid* grid, std::string_view grid_where);

  const Trajectory& trajectory() const { return trajectory_; }
  const Centreline& path_centreline() const { return path_; }
  const sim::DuctEntry& entry() const { return entry_; }
  const DistanceGrid* grid() const { return grid_; }
  double target_arc_mm() const { return trajectory_.target_arc_mm(); }

  // Level 3 in a moving duct: every run with contact takes the wall of `motion` at its step's
  // time (stages/simulate/moving_wall.hpp), as endoproto-simulate --duct-motion does. `duct` is
  // the centreline whose radii a pulsation scales; the wall's entry is the introducer's end for
  // chains of radius link_radius_mm (the base design's: every candidate shares its diameter).
  // Throws FormatError(motion.where, <the motion's fields>, ...) as endoproto-simulate does when
  // the motion moves that entry out of the lumen within duration_s (the longest run), and
  // std::invalid_argument without a grid.
  void set_motion(DuctMotion motion, const Centreline& duct, double link_radius_mm, double duration_s);
  const DuctMotion* motion() const { return motion_.get(); }

  // Pushes the design in (contact when the task has a grid and `contact` is set), with the
  // design's controller (follow or agents; passive refused by the caller). Throws
  // sim::SimulationError on divergence.
  DuctRunMeasures run(const ChainDesign& design, bool contact, const DuctRunSettings& settings) const;

 private:
  Trajectory trajectory_;
  Centreline path_;
  sim::DuctEntry entry_;
  const DistanceGrid* grid_ = nullptr;
  std::shared_ptr<const PolylineDistance> distance_;
  std::shared_ptr<const DuctMotion> motion_;     // null: the duct stands still
  std::shared_ptr<const sim::MovingWall> wall_;  // over motion_ and grid_
  double wall_link_radius_mm_ = 0.0;
};

}  // namespace endoproto
