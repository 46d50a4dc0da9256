// Levels 2 and 3 of the optimisation, the mechanical levels the paper planned (ISR 2002, section
// 2.3.4). A genome (mechanical_genes.hpp) is a ChainDesign, simulated in-process and scored by a
// cost J >= 0; fitness f = 1 / (1 + J) in (0, 1]; a diverging run scores J = 1000.
// Level 2, without contact: the Figure 4 step experiment on the candidate's chain (response =
// the slowest joint's last entry into the +-5 % band, overshoot the largest) and a follow run
// along the trajectory (tracking = RMS distance of joints, midpoints and tip):
//   J2 = 0.4 tracking / 1 mm + 0.2 response / 0.4 s + 0.2 overshoot / 1 deg + 0.2 energy / 20 J.
// Level 3, the chain pushed into the duct with contact against the distance grid, with the
// design's controller (follow by default), at the simulator's implicit duct step:
//   J3 = 20 (1 - reach_fraction) + 0.3 mean_force / 1 mN + 0.3 max_force / 50 mN
//        + 0.4 energy / 20 J,
// so that falling 5 % short of the target costs more than the other terms of a typical design:
// reaching weighs most. Energy is the SMA heating energy (J). Weights and scales are settings
// (MechanicalWeights), written in the report.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "formats/chain_design.hpp"
#include "stages/optimise/mechanical_genes.hpp"
#include "stages/optimise/mechanical_task.hpp"
#include "stages/optimise/objective.hpp"

namespace endoproto {

// One term: cost += weight * value / scale.
struct CostTerm {
  double weight = 0.0;
  double scale = 1.0;
};

struct MechanicalWeights {
  // Level 2
  CostTerm tracking{0.4, 1.0};   // mm, RMS distance to the trajectory (follow run)
  CostTerm response{0.2, 0.4};   // s, slowest joint's response time (step experiment)
  CostTerm overshoot{0.2, 1.0};  // degrees, largest overshoot (step experiment)
  CostTerm energy2{0.2, 20.0};   // J, both experiments
  // Level 3
  CostTerm reach{20.0, 1.0};        // 1 - reach_fraction
  CostTerm mean_force{0.3, 0.001};  // N
  CostTerm max_force{0.3, 0.05};    // N
  CostTerm energy3{0.4, 20.0};      // J
};

struct MechanicalSettings {
  int level = 2;                 // 2 or 3
  double step_order_deg = 10.0;  // level 2 step experiment: the paper's Figure 4 order
  double step_duration_s = 1.5;  // the paper's response is about 0.4 s
  DuctRunSettings duct;
  MechanicalWeights weights;
  double diverged_cost = 1000.0;
};

// The documented settings of a level: level 2 integrates semi-implicitly at the stable step
// without contact (1e-4 s for most designs), level 3 implicitly at 5e-4 s (see above). Level 2
// keeps the semi-implicit scheme because its step experiment measures overshoot, which the
// implicit scheme's numerical damping would lower, and semi-implicit because it takes the
// sheath damping implicitly: with RK4 the stable step falls as the damping
// gene grows (c / I of a 4 mm link reaches 7.7e4 /s at 0.05 N mm s/rad, a 1.8e-5 s step), which
// made a candidate's cost vary fivefold with one gene; semi-implicit, a step costs one
// derivative instead of four and its bound comes from the springs alone.
//
// Default budgets (endoproto-optimise): level 2 population 16 x 10 generations (166
// evaluations), level 3 12 x 8 (100). Measured on the aorta (left iliac branch, 9-11 links,
// 5 mm/s): level 2 100 s of CPU for the 166 (0.6 s each); level 3 3.4 s of CPU per evaluation
// with the former semi-implicit step at 3e-5 s, 0.18 s with the implicit step at 5e-4 s (the
// 100: 18 s of CPU, 24 s of wall time on 2 shared cores). The report's cpu_time_s and
// scripts/bench-optimise give the figures of a run.
MechanicalSettings default_mechanical_settings(int level);

// Everything an evaluation measures, in figure_names() order. NaN where a figure does not apply
// (no step experiment at level 3, no time to target when it was not reached). eval_wall_time_s,
// the evaluation's wall time, is the only figure that is not a function of the design.
#define ENDOPROTO_MECHANICAL_FIGURES(X)                                                                  \
  X(cost) X(n_links) X(total_length_mm) X(reached_index) X(target_index) X(reach_fraction)               \
  X(max_distance_mm) X(mean_distance_mm) X(rms_distance_mm) X(diverged)                                  \
  X(dt_s) X(simulated_time_s) X(steps) X(reached_depth_mm) X(reached_target) X(time_to_target_s)         \
  X(stalled) X(stall_time_s) X(max_contact_force_N) X(mean_contact_force_N) X(contact_impulse_Ns)        \
  X(max_penetration_mm) X(max_self_overlap_mm) X(max_centreline_deviation_mm) X(sma_energy_J)            \
  X(step_response_time_s) X(step_overshoot_deg) X(step_steady_error_deg) X(step_energy_J) X(step_dt_s)   \
  X(term_tracking) X(term_response) X(term_overshoot) X(term_energy) X(term_reach) X(term_mean_force)    \
  X(term_max_force) X(eval_wall_time_s)

struct MechanicalFigures {
#define ENDOPROTO_FIGURE_FIELD(name) double name = std::numeric_limits<double>::quiet_NaN();
  ENDOPROTO_MECHANICAL_FIGURES(ENDOPROTO_FIGURE_FIELD)
#undef ENDOPROTO_FIGURE_FIELD
  std::string divergence;  // the simulator's message when diverged (not in the figures vector)

  std::vector<double> pack() const;
  static MechanicalFigures unpack(const std::vector<double>& figures);
  static std::vector<std::string> names();
};

class MechanicalObjective : public Objective {
 public:
  // `task` must outlive the objective; level 3 needs a task with a grid. Throws
  // std::invalid_argument naming a bad setting.
  MechanicalObjective(ChainDesign base, LengthsTable table, const MechanicalTask& task,
                      const MechanicalSettings& settings);

  const GenomeLayout& layout() const override { return layout_; }
  std::vector<std::string> figure_names() const override { return MechanicalFigures::names(); }
  Evaluation evaluate(const Genome& genome, const EvaluationContext& context) const override;

  ChainDesign decode(const Genome& genome) const { return decode_mechanical(base_, table_, genome); }
  // The same evaluation for any design (the reference: level 1's lengths, default actuators).
  MechanicalFigures evaluate_design(const ChainDesign& design) const;
  static double fitness_from_cost(double cost) { return 1.0 / (1.0 + cost); }

  const ChainDesign& base_design() const { return base_; }
  const LengthsTable& table() const { return table_; }
  const MechanicalSettings& settings() const { return settings_; }
  const MechanicalTask& task() const { return task_; }

 private:
  ChainDesign base_;
  LengthsTable table_;
  const MechanicalTask& task_;
  MechanicalSettings settings_;
  GenomeLayout layout_;
};

}  // namespace endoproto
