// Multi-agent control (paper, section 2.3.3, after Duhaut's multi-agent inverse kinematics):
// the chain's conformation is driven by contact alone, by independent agents that exchange no
// global information.
//
// Agents. Every link i carries a force sensor (the paper's piezoelectric film; here the sum of
// the link's contact normal forces in its own frame, ContactSummary::body_normal_force_local_N,
// pointing from the link into the wall) and is the sensing link of one agent. The agent spans
// K = links_per_agent consecutive links around it, links i - K/2 + 1 .. i + K/2, and commands
// their joints (joint j turns link j). The joint axes alternate between x and y, so one axis
// type bends the chain in one plane only: in 3D an agent needs two joints of each type, one
// before its sensing link and one after it, which makes four links (the paper: at least two
// links in 2D, four in 3D).
//
// Protocol of agent i, every control period, with F the sensed force (link i frame):
//   1. |F| <= threshold_N: no contact; its orders relax towards zero with the time constant
//      relax_time_s (a free link gives back what it took, so the chain straightens again behind
//      a bend instead of keeping every bend it met), and are dropped below release_rad.
//   2. Otherwise, for each axis type t in {x, y}: p_t is the last joint of type t at or before i
//      in the agent, n_t the first joint of type t after i in the agent. u_t is the displacement
//      of the sensing point (link i's centre) per radian of joint p_t, computed in link i's frame
//      from the agent's own joint angles (joint i and i - 1 only: local information). The force
//      component along it, F_t = F . u_t / |u_t| (N), is the interaction that turning p_t changes;
//      the agent's order amplitude m_t (rad) moves against it, integrating
//          dm_t/dt = -(gain_rad_per_N / integration_time_s) (|F| - threshold_N) / |F| * F_t,
//      so the order keeps growing until the interaction falls to the threshold: the actuators,
//      not the wall, come to hold the bend.
//   3. The agent sends +m_t to joint p_t (to reduce the interaction) and -m_t to joint n_t (the
//      opposite order): between the two joints the chain is tilted away from the wall, beyond
//      n_t it is shifted sideways but keeps its orientation, so an agent never turns the head.
//      An agent without n_t (near the head) sends the first order only; without p_t (near the
//      base) it has no order for that axis.
//   4. Joint j's order is the sum of the orders it receives, clamped to the joint's stop, and
//      goes through the SMA servo of the joint (a PI controller on the angle error setting the
//      heating power), as the follow controller's orders do. A joint that receives no order is
//      not driven at all: it is left to its springs as under the passive controller, so the
//      agents stiffen nothing where nothing touches.
// The controller is deterministic: no random draw; same inputs, same orders.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim {

class AgentsController {
 public:
  // Allocates the agents' state from the model (links, axes, AgentParams).
  explicit AgentsController(const SimulationModel& model);

  void reset();  // every order amplitude back to zero

  // One control period of `period_s`: reads each link's sensed force (N + 1 entries, body
  // frames, [0] ignored) and the joint angles q (N + 1), updates every agent and writes the
  // summed joint orders (rad) into orders (N + 1 entries, [0] untouched) and whether each joint
  // receives an order into engaged (N + 1, [0] = 0). Allocates nothing.
  void update(const std::vector<Vec3>& sensed_force_local_N, const Eigen::Ref<const Eigen::VectorXd>& q,
              double period_s, Eigen::VectorXd& orders, std::vector<char>& engaged);

  // Amplitude below which a relaxing agent drops its order, rad (0.1 degree: a tenth of the
  // servo's steady error).
  static constexpr double release_rad = 1.7453292519943295e-3;

  int links() const { return n_; }
  // Order amplitude of agent i (1..N) on axis type 0 (x) or 1 (y), and the joints it commands
  // (0 when it has none).
  double amplitude(int agent, int type) const { return m_[static_cast<size_t>(2 * agent + type)]; }
  int preceding_joint(int agent, int type) const { return p_[static_cast<size_t>(2 * agent + type)]; }
  int next_joint(int agent, int type) const { return nx_[static_cast<size_t>(2 * agent + type)]; }

 private:
  const SimulationModel* model_;
  int n_ = 0;
  std::vector<double> m_;  // 2 (N + 1): order amplitude per agent and axis type
  std::vector<int> p_, nx_;
};

}  // namespace endoproto::sim
