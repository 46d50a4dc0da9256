#include "stages/simulate/model_from_design.hpp"

#include <cmath>
#include <numbers>

namespace endoproto::sim {

namespace {
constexpr double kMm = 1e-3;            // mm -> m
constexpr double kNmm = 1e-3;           // N mm -> N m
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

SmaSpringParams sma_spring_params(const SmaDesign& s) {
  SmaSpringParams p;
  p.wire_diameter_m = s.wire_diameter_mm * kMm;
  p.coil_diameter_m = s.coil_diameter_mm * kMm;
  p.active_coils = s.active_coils;
  p.G_austenite_Pa = s.G_austenite_GPa * 1e9;
  p.G_martensite_Pa = s.G_martensite_GPa * 1e9;
  p.residual_extension_m = s.delta_L_mm * kMm;
  p.M_f_C = s.M_f_C;
  p.M_s_C = s.M_s_C;
  p.A_s_C = s.A_s_C;
  p.A_f_C = s.A_f_C;
  // A stated wire mass overrides the geometric one through an equivalent density, so heat
  // capacity and the latent heat scale with it while the convective surface stays geometric.
  p.density_kg_m3 = s.wire_density_kg_m3;
  if (s.wire_mass_mg) {
    SmaSpringParams unit = p;
    unit.density_kg_m3 = 1.0;
    p.density_kg_m3 = *s.wire_mass_mg * 1e-6 / unit.wire_mass_kg();
  }
  p.specific_heat_J_kgK = s.heat_capacity_J_per_kgK;
  p.latent_heat_J_kg = s.latent_heat_J_per_kg;
  p.convection_W_m2K = s.convection_W_per_m2K;
  p.ambient_C = s.ambient_C;
  p.max_power_W = s.max_power_W;
  return p;
}

SimulationModel model_from_design(const ChainDesign& design, std::string_view where) {
  validate_chain_design(design, where);
  SimulationModel m;
  const int n = design.link_count();
  std::vector<double> lengths_m;
  lengths_m.reserve(static_cast<size_t>(n));
  for (double l : design.links.lengths_mm) lengths_m.push_back(l * kMm);
  const double r = 0.5 * design.links.diameter_mm * kMm;
  const double ri = 0.5 * design.links.inner_diameter_mm * kMm;
  double m1 = 0.0;
  Vec3 com;
  Mat3 inertia;
  cylinder_body(lengths_m[0], r, ri, design.links.density_kg_m3, m1, com, inertia);
  m.chain = make_cylinder_chain(lengths_m, r, ri, design.links.density_kg_m3, m1);
  for (int j = 1; j <= n; ++j)
    m.chain.axis[j] = joint_axis(design, j) == endoproto::JointAxis::X ? JointAxis::X : JointAxis::Y;

  JointParams jp;
  jp.stiffness_Nm_rad = design.joints.stiffness_Nmm_per_rad * kNmm;
  jp.damping_Nms_rad = design.joints.damping_Nmms_per_rad * kNmm;
  jp.limit_rad = design.joints.limit_deg * kDeg;
  jp.limit_stiffness_Nm_rad = design.joints.limit_stiffness_Nmm_per_rad * kNmm;
  m.joints.assign(static_cast<size_t>(n + 1), jp);

  SmaJointParams sp;
  sp.spring = sma_spring_params(design.sma);
  sp.lever_arm_m = design.sma.lever_arm_mm * kMm;
  sp.prestrain_m = design.sma.prestrain_mm * kMm;
  m.sma.assign(static_cast<size_t>(n + 1), sp);

  const ContactDesign& c = design.contact;
  m.contact.law = c.model == ContactModel::KelvinVoigt ? ContactLaw::KelvinVoigt : ContactLaw::HuntCrossley;
  m.contact.hunt_crossley_exponent = c.hunt_crossley_exponent;
  if (m.contact.law == ContactLaw::KelvinVoigt) {
    m.contact.stiffness_N_m = c.stiffness_N_per_mm / kMm;
  } else {
    // The design writes k delta (delta / 1 mm)^(p-1) with k in N/mm; the solver k delta^p with
    // delta in m: k_SI = k_N_per_mm * 1000^p.
    m.contact.stiffness_N_m = c.stiffness_N_per_mm * std::pow(1.0 / kMm, c.hunt_crossley_exponent);
  }
  m.contact.damping_Ns_m = c.damping_Ns_per_mm / kMm;
  m.contact.hunt_crossley_alpha_s_m = c.hunt_crossley_alpha_s_per_mm / kMm;
  m.contact.friction_coefficient = c.friction_coefficient;
  m.contact.friction_regularisation_m_s = c.friction_regularisation_mm_per_s * kMm;
  // Link against link: the wall's linear law at the same per-point stiffness and damping.
  m.self_collision.stiffness_N_m = c.stiffness_N_per_mm / kMm;
  m.self_collision.damping_Ns_m = c.damping_Ns_per_mm / kMm;
  m.rings_per_link = c.rings_per_link;
  m.points_per_ring = c.points_per_ring;

  m.servo.kp_W_rad = design.controller.kp_W_per_rad;
  m.servo.ki_W_rad_s = design.controller.ki_W_per_rad_s;
  m.agents.threshold_N = design.controller.agents.threshold_N;
  m.agents.yield_gain = design.controller.agents.yield_gain;
  m.agents.opposite_order_fraction = design.controller.agents.opposite_order_fraction;
  m.agents.links_per_agent = design.controller.agents.links_per_agent;
  m.controller = design.controller.type;
  m.insertion_speed_m_s = design.base.insertion_speed_mm_per_s * kMm;
  m.max_insertion_force_N = design.base.max_insertion_force_N;
  return m;
}

}  // namespace endoproto::sim
