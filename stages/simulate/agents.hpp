// Multi-agent control (paper, section 2.3.3, after Duhaut's multi-agent inverse kinematics):
// the chain's conformation is driven by contact alone, by agents that know their own links and
// talk to their two neighbours only: no centreline, no map of the duct, no world position.
//
// Sensors. Every link i carries a force sensor (the paper's piezoelectric film; here the sum of
// the link's contact normal forces in its own frame, ContactSummary::body_normal_force_local_N,
// pointing from the link into the wall), read as a force applied at the link's centre.
//
// Agents. Agent j owns joint j and the K = links_per_agent links j .. j + K - 1 that follow it
// (agents overlap, one per joint). The joint axes alternate between x and y, so one axis type
// bends the chain in one plane only: an agent needs two joints of each type to both relieve a
// contact and give the opposite order, which makes four links in 3D (the paper: at least two
// links in 2D, four in 3D).
//
// Protocol, every control period, from the head to the base (one message per neighbour):
//   1. Agent j receives from agent j + 1 the wrench W_{j+1} (force and moment, in link j + 1's
//      frame, about joint j + 1) of all contact forces on links j + 1 .. N, and whether any of
//      those links senses more than threshold_N. It moves the wrench to its own frame through
//      joint j + 1's angle and link j's length, adds its own link's sensed force (reversed: the
//      wall's push on the link), and passes W_j on to agent j - 1.
//   2. The component of W_j's moment along joint j's axis, M_j (N m), is the wall's torque on the
//      joint: what bends the chain into the duct's shape against the sheath and the SMA springs.
//      The agent orders the joint to yield to it, past where the wall alone would push it:
//          order_j = q_j + yield_gain * M_j / k_j,
//      with k_j the joint's passive stiffness (sheath plus both springs, martensitic). The
//      order leads the angle while the wall pushes, so the joint's SMA servo takes over the
//      bending moment and the wall's force falls (the interaction decreases); at M_j = 0 the
//      order is the angle itself and the servo holds what it carries.
//   3. It sends the opposite order, -opposite_order_fraction * yield_gain * M_j / k_j, to the
//      next joint of the same axis type among its own links (j + 2 with alternating axes, when
//      K >= 3): a fraction of the tilt is undone beyond it, so the distal chain, and the head,
//      keep part of their orientation. The paper's protocol gives the whole opposite order
//      (fraction 1), which in a bend undoes what the next agent does: every joint there has to
//      turn the same way.
//   4. A joint is driven (its order goes through the SMA servo, a PI on the angle error setting
//      the heating power, as the follow controller's orders do) while some link at or beyond it
//      senses more than threshold_N, or did within relax_time_s, or it receives an opposite
//      order; otherwise it is left to its springs as under the passive controller, so the
//      agents stiffen nothing where nothing touches. Orders are clamped to the joint's stop.
//      A run in a duct (duct_run.hpp) also leaves undriven the joints still in the introducer,
//      which holds them straight: the drive's position says which they are.
// The wall's moment about joint j takes in every contact beyond it (step 1's chain of messages),
// not only the agent's own links: a contact at the head bends the whole chain behind it, and a
// joint that yields to its own links' forces alone pushes the others into the wall.
// The controller is deterministic: no random draw; same inputs, same orders.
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
