// SimulationModel: everything constant about one simulation, built from a ChainDesign (mm, N mm,
// degrees, GPa as the design file writes them) into the solver's SI units (m, kg, s, N, rad, W).
//
//   links     ChainModel of hollow or solid cylinders (formats/chain_design.hpp LinkDesign), the
//             carriage weighing as much as link 1 (its mass only enters the reported drive force
//             when the insertion is prescribed)
//   joints    per joint j = 1..N (index 0 unused): sheath stiffness and damping, symmetric stop
//             as a stiff one-sided spring
//   sma       per joint: the two identical antagonistic springs, lever arm and prestrain
//   contact   the penalty law and the interaction-point layout
//   servo     the PI gains shared by the follow and agents controllers
//
// The base frame is the project frame in metres (world_m = LPS_mm / 1000); the caller places it.
#pragma once

#include <vector>

#include "formats/chain_design.hpp"
#include "stages/simulate/chain_model.hpp"
#include "stages/simulate/contact.hpp"
#include "stages/simulate/sma_actuator.hpp"

namespace endoproto::sim {

struct JointParams {
  double stiffness_Nm_rad = 0.0;        // sheath, tau = -k theta
  double damping_Nms_rad = 0.0;         // sheath, tau = -c theta_dot
  double limit_rad = 0.0;               // symmetric stop |theta| <= limit
  double limit_stiffness_Nm_rad = 0.0;  // one-sided spring beyond the stop
};

struct SmaJointParams {
  SmaSpringParams spring;      // both springs of the joint
  double lever_arm_m = 0.0;    // a
  double prestrain_m = 0.0;    // extension of each spring at theta = 0
};

struct ServoParams {
  double kp_W_rad = 0.0;
  double ki_W_rad_s = 0.0;
  // The driver never heats a wire past A_f + this margin (C): above A_f the spring is fully
  // austenitic, more heat gives no force and only delays its cooling (and ages NiTi). Drivers
  // know the wire temperature from its resistance, the usual SMA feedback.
  double overheat_margin_C = 5.0;
};

// Multi-agent controller (stages/simulate/agents.hpp). Threshold, gains and links per agent
// come from the design; the release time is the model's own.
struct AgentParams {
  double threshold_N = 0.0;
  double yield_gain = 0.0;
  double opposite_order_fraction = 0.0;
  int links_per_agent = 4;
  // Time a joint stays driven after the last contact sensed at or beyond it, s. Default 1: the
  // time an insertion at the default 5 mm/s takes to move a link by about its own length, so a
  // bend is given back once the links have moved past it.
  double relax_time_s = 1.0;
};

// Link-versus-link collision (stages/simulate/self_collision.hpp): each link is a capsule of
// the link radius around its axis; two links that are not neighbours (|i - j| >= 2) and whose
// capsules overlap by delta feel f = max(0, k delta + c delta_dot) along the line of their
// closest axis points, equal and opposite. Default on: in a duct the wall keeps the links apart
// and the check is a bounding-sphere test per pair; in a wide cavity or a folded chain it is what
// keeps the chain from passing through itself.
struct SelfCollisionParams {
  bool enabled = true;
  double stiffness_N_m = 500.0;  // default: the wall's per-point stiffness (ContactParams)
  double damping_Ns_m = 0.5;
};

struct SimulationModel {
  ChainModel chain;
  std::vector<JointParams> joints;   // N + 1, [0] unused
  std::vector<SmaJointParams> sma;   // N + 1, [0] unused
  ContactParams contact;
  int rings_per_link = 3;
  int points_per_ring = 8;
  ServoParams servo;
  AgentParams agents;
  SelfCollisionParams self_collision;
  ControllerType controller = ControllerType::Passive;
  double insertion_speed_m_s = 0.0;
  double max_insertion_force_N = 0.0;
};

// SmaDesign (mm, GPa, mg) -> SmaSpringParams (m, Pa, kg).
SmaSpringParams sma_spring_params(const SmaDesign& sma);

// Validates the design (validate_chain_design, errors naming `where` and the JSON path) and
// converts it. The chain's base is left at the identity placement with gravity off.
SimulationModel model_from_design(const ChainDesign& design, std::string_view where = "design");

}  // namespace endoproto::sim
