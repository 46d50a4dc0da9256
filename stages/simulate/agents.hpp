// Multi-agent control (paper, section 2.3.3, after Duhaut): the chain's conformation driven by
// contact alone, by agents that talk to their two neighbours only (no centreline, no map).
// Sensors: each link's contact normal force in its own frame (ContactSummary::
// body_normal_force_local_N), read at the link's centre. Agent j owns joint j and links
// j .. j + K - 1 (K = links_per_agent; four in 3D, the axes alternating x and y).
// Each control period, head to base:
//   1. agent j takes from agent j + 1 the wrench (N, N m, about joint j + 1) of the contacts on
//      links j + 1 .. N, moves it to its own frame, adds its link's force and passes it on;
//   2. with M_j the moment along joint j's axis and k_j the joint's passive stiffness, it orders
//      order_j = q_j + yield_gain * M_j / k_j: the joint yields to the wall, its servo takes the
//      bending moment and the force falls;
//   3. it sends -opposite_order_fraction * yield_gain * M_j / k_j to the next joint of the same
//      axis among its links, so the head keeps part of its orientation (the paper's fraction 1
//      undoes the next agent's work in a bend);
//   4. a joint is driven while a link at or beyond it senses more than threshold_N (or did within
//      relax_time_s) or it receives an order; otherwise it is left to its springs. Joints still
//      in the introducer are never driven. Deterministic: same inputs, same orders.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim {

class AgentsController {
 public:
  // Allocates the agents' state from the model (links, axes, stiffnesses, AgentParams).
  explicit AgentsController(const SimulationModel& model);

  void reset();  // every agent free, every joint released

  // One control period of `period_s`: reads each link's sensed force (N + 1 entries, body
  // frames, [0] ignored) and the joint angles q (N + 1), runs the protocol and writes the
  // joint orders (rad) into orders (N + 1 entries, [0] untouched) and whether each joint is
  // driven into engaged (N + 1, [0] = 0). Allocates nothing.
  void update(const std::vector<Vec3>& sensed_force_local_N, const Eigen::Ref<const Eigen::VectorXd>& q,
              double period_s, Eigen::VectorXd& orders, std::vector<char>& engaged);

  int links() const { return n_; }
  // The wall's torque about joint j (1..N) at the last update, N m (step 2).
  double wall_moment_Nm(int joint) const { return moment_[static_cast<size_t>(joint)]; }
  // The joint agent j sends its opposite order to (0 when none), and joint j's passive
  // stiffness k_j, N m / rad.
  int next_joint(int joint) const { return next_[static_cast<size_t>(joint)]; }
  double stiffness_Nm_rad(int joint) const { return stiffness_[static_cast<size_t>(joint)]; }

 private:
  const SimulationModel* model_;
  int n_ = 0;
  std::vector<int> next_;          // N + 1: next joint of the same type within the agent
  std::vector<double> stiffness_;  // N + 1: k_j
  std::vector<double> moment_;     // N + 1: M_j
  std::vector<double> hold_s_;     // N + 1: time left before joint j is released, s
};

}  // namespace endoproto::sim
