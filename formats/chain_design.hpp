// ChainDesign: the constant description of an articulated SMA endoscope that the simulator takes
// as it is and the genetic optimiser writes (Dumont, Kuhl, Bidaud, "Simulating and optimizing
// active endoscope prototypes", ISR 2002, sections 2.1 and 2.3.2-2.3.3).
//
// The chain: N rigid cylindrical links from the base (link 1) to the head (link N). Joint i is a
// pin joint between link i-1 and link i (joint 1 between the insertion carriage and link 1), so
// there are N joints; their axes are normal to the link axis z and alternate by 90 degrees. Each
// joint is driven by two antagonistic SMA coil springs and restrained by the polymer sheath
// (stiffness, damping). Interaction points on each link's surface meet the duct's distance grid.
//
// Units are in every field name and JSON key (mm, N, s, W, degrees C, GPa, ...), chosen for the
// scale of the device: millimetres, newtons, seconds. Frames: link-local only (z along the link).
//
// JSON encoding (every key is optional unless stated; missing keys take the defaults below,
// unknown keys are refused so a typo cannot pass silently):
//   {"format": "endoproto-chain-design", "version": 1,          (both required)
//    "name": "...", "description": "...",
//    "links":      {"lengths_mm": [...] (required), "diameter_mm", "inner_diameter_mm", "density_kg_m3"},
//    "joints":     {"axis_pattern": "alternate_xy" | ["x", "y", ...], "stiffness_Nmm_per_rad",
//                   "damping_Nmms_per_rad", "limit_deg", "limit_stiffness_Nmm_per_rad"},
//    "sma":        {"wire_diameter_mm", ..., see SmaDesign},
//    "contact":    {"model": "kelvin_voigt" | "hunt_crossley", ..., see ContactDesign},
//    "controller": {"type": "passive" | "follow" | "agents", "kp_W_per_rad", "ki_W_per_rad_s",
//                   "agents": {"threshold_N", "yield_gain", "opposite_order_fraction",
//                              "links_per_agent"}},
//    "base":       {"insertion_speed_mm_per_s", "max_insertion_force_N"}}
// The JSON path of a field is its C++ path: design.sma.A_f_C is "sma.A_f_C".
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace endoproto {

// Geometry and material of the links. Diameter and material are shared by all links; each link
// has its own length (the optimiser's variable).
struct LinkDesign {
  // Length of each link along its axis, base first, mm. Required; 1 to 1000 links, each in
  // (0, 1000) mm. The paper's optimiser draws 4 to 18 mm in steps of 2 mm.
  std::vector<double> lengths_mm;
  // Outer diameter, mm. Default 3: fits the common iliac arteries (lumen radius ~3-4 mm) with
  // clearance; micro-catheter modules of the period are a few mm wide.
  double diameter_mm = 3.0;
  // Inner diameter of a hollow link (a tube carrying the springs and wires), mm; 0 = solid.
  // Default 0: the solid cylinder of MODELS.md (upper bound on inertia).
  double inner_diameter_mm = 0.0;
  // Density of the link material, kg/m^3. Default 7900: stainless steel (a 10 mm x 2 mm steel
  // link weighs about 0.25 g).
  double density_kg_m3 = 7900.0;

  bool operator==(const LinkDesign&) const = default;
};

enum class JointAxis { X, Y };  // axis of link i-1's frame about which joint i turns
enum class AxisPattern {
  AlternateXY,  // joint 1 about x, joint 2 about y, joint 3 about x, ... (the paper's 90 degrees)
  Explicit,     // JointDesign::axes, one per joint
};

// Pin joints and the polymer sheath that restrains them: passive torque
// tau_p = -stiffness * theta - damping * theta_dot, plus a stiff one-sided spring past the limit.
struct JointDesign {
  AxisPattern axis_pattern = AxisPattern::AlternateXY;
  std::vector<JointAxis> axes;  // Explicit only: one per joint (= per link)
  // Sheath bending stiffness per joint, N mm/rad. Default 0.5: a 10 degree bend costs
  // 0.09 N mm, half the ~0.19 N mm the default SMA pair gives at the straight pose with a 1 mm
  // lever arm, so the actuators dominate (the paper does not identify the sheath).
  double stiffness_Nmm_per_rad = 0.5;
  // Sheath viscous damping per joint, N mm s/rad. Default 0.01: time constant damping /
  // stiffness = 20 ms, an order below the paper's 0.4 s response, so it damps link oscillation
  // without setting the response time.
  double damping_Nmms_per_rad = 0.01;
  // Mechanical stop, symmetric, degrees, in (0, 180]. Default 30: adjacent modules of a few mm
  // collide beyond a few tens of degrees.
  double limit_deg = 30.0;
  // Stiffness of the one-sided spring beyond the stop, N mm/rad. Default 50: 100 times the
  // sheath, a nearly rigid stop that explicit integrators still resolve.
  double limit_stiffness_Nmm_per_rad = 50.0;

  bool operator==(const JointDesign&) const = default;
};

// One SMA coil spring (both springs of a joint are identical) and its thermal environment.
// Model (MODELS.md): Liang-Rogers cosine phase kinetics, Ikuta-style spring
// k(xi) = G(xi) d^4 / (8 D^3 n), G(xi) = G_A + xi (G_M - G_A), force F = k(xi) (delta - xi delta_L),
// heat balance m c dT/dt = P - h A (T - T_amb). Defaults: a 0.15 mm NiTi wire of the "70 C"
// actuator grade (Dynalloy Flexinol LT datasheet orders of magnitude).
struct SmaDesign {
  double wire_diameter_mm = 0.15;   // d; Flexinol is sold in 0.025-0.5 mm
  double coil_diameter_mm = 1.0;    // D, mean coil diameter; must exceed d. Fits in a 3 mm link
  double active_coils = 10.0;       // n, number of active turns (may be fractional)
  double G_austenite_GPa = 22.0;    // G_A, shear modulus of the hot phase (NiTi: 20-25 GPa)
  double G_martensite_GPa = 7.5;    // G_M, shear modulus of the cold phase (NiTi: 7-8 GPa); < G_A
  // Transformation temperatures, degrees C (Flexinol LT: M_f 42, M_s 52, A_s 68, A_f 78; all
  // above body temperature, so the wire stays martensitic in the body until heated).
  // Required order: M_f < M_s, A_s < A_f, M_f <= A_s, M_s <= A_f.
  double M_f_C = 42.0;  // martensite finish (cooling)
  double M_s_C = 52.0;  // martensite start (cooling)
  double A_s_C = 68.0;  // austenite start (heating)
  double A_f_C = 78.0;  // austenite finish (heating)
  // delta_L: extension the spring keeps without stress when fully martensitic, mm. Default 2.
  double delta_L_mm = 2.0;
  // Distance from the joint axis to each spring's line of action, mm: tau = a (F_1 - F_2).
  // Default 1: springs inside a 3 mm link.
  double lever_arm_mm = 1.0;
  // Extension of each spring at theta = 0 from its memorised (austenite) length, mm. Default 1:
  // half of delta_L, and more than lever_arm * limit (0.52 mm), so a spring never shortens past
  // its memorised length within the joint's range.
  double prestrain_mm = 1.0;
  // Mass of one spring's wire, mg. Unset: derived from the geometry (sma_wire_mass_mg); the
  // default spring weighs about 3.6 mg.
  std::optional<double> wire_mass_mg;
  double wire_density_kg_m3 = 6450.0;        // NiTi, used when wire_mass_mg is unset
  double heat_capacity_J_per_kgK = 837.0;    // c_p of NiTi (0.2 cal/g/K)
  // Latent heat of the transformation, J/kg (Flexinol: 24.2 kJ/kg); 0 drops the term.
  double latent_heat_J_per_kg = 24200.0;
  // Convection coefficient h at the wire surface, W/(m^2 K). Default 200: between still air
  // (tens) and flowing liquid (thousands); cooling time constant rho c d / (4 h) ~ 1 s for the
  // default wire, which makes cooling the slow side as it is in practice.
  double convection_W_per_m2K = 200.0;
  double ambient_C = 37.0;          // T_amb: body temperature
  // Largest electrical power per spring, W (>= 0). Default 1: heats the default spring from 37 C
  // through A_f, latent heat included, in about 0.2-0.3 s, the paper's response time scale.
  double max_power_W = 1.0;
  // Electrical resistance of one spring, ohm, for reporting current i = sqrt(P / R). Default
  // 1.7: 31 mm of 0.15 mm Flexinol at 55 ohm/m.
  double electrical_resistance_ohm = 1.7;

  bool operator==(const SmaDesign&) const = default;
};

enum class ContactModel {
  KelvinVoigt,   // f = max(0, k delta + c delta_dot): the paper's compliance model
  HuntCrossley,  // f = max(0, k delta (delta / 1 mm)^(p-1) (1 + 1.5 alpha delta_dot)): no jump at impact
};

// Contact between interaction points on the links' surfaces and the duct wall (distance grid).
// The paper does not identify tissue parameters (it says so); defaults are orders of magnitude.
struct ContactDesign {
  ContactModel model = ContactModel::KelvinVoigt;
  // Normal stiffness per interaction point, N/mm. Default 0.5 (500 N/m, MODELS.md); for
  // Hunt-Crossley the same k gives the same force at 1 mm depth.
  double stiffness_N_per_mm = 0.5;
  // Normal damping per interaction point (Kelvin-Voigt), N s/mm. Default 0.0005: 0.7 of the
  // critical damping 2 sqrt(k m) of a 0.25 g link resting on one point.
  double damping_Ns_per_mm = 0.0005;
  double hunt_crossley_exponent = 1.5;          // p, in [1, 3]; 1.5 is Hertz's sphere
  double hunt_crossley_alpha_s_per_mm = 0.0002;  // alpha (0.2 s/m), dissipation per unit velocity
  // Coulomb friction coefficient (>= 0), regularised f_t = -mu |f_n| v_t / sqrt(|v_t|^2 + eps^2).
  // Default 0.1: a lubricated polymer sheath on mucosa or endothelium.
  double friction_coefficient = 0.1;
  double friction_regularisation_mm_per_s = 1.0;  // eps, > 0
  // Interaction points: points_per_ring evenly spaced around the circumference, on
  // rings_per_link rings evenly spaced along each link. Defaults 8 and 3.
  int points_per_ring = 8;
  int rings_per_link = 3;

  bool operator==(const ContactDesign&) const = default;
};

enum class ControllerType {
  Passive,  // no power: the chain is pushed and bent by contact only
  Follow,   // trajectory follow-up: joint angle orders from the trajectory, PI per joint
  Agents,   // multi-agent: joints yield to the torque of the contact sensed at and beyond them
};

// Multi-agent control (paper 2.3.3, stages/simulate/agents.hpp): agents of links_per_agent
// consecutive links (the paper: at least 2 for stability, 4 in 3D because the axes alternate)
// pass the wrench of the contact they sense towards the base; while a link at or beyond a
// joint senses more than threshold_N, the joint is ordered to yield to the wall's torque on it,
// yield_gain times past where the wall alone would push it, and the next joint of its type the
// opposite order, opposite_order_fraction of it, keeping part of the head's orientation.
struct AgentsDesign {
  // Sensed force below which a link reports no contact, N. Default 1 mN: a passive chain of the
  // default design bears 10 to 30 mN on the wall in a tortuous duct, spread over its links, a
  // few mN each; piezoelectric films resolve well below that.
  double threshold_N = 0.001;
  double yield_gain = 1.0;               // >= 0. Default 1: the order leads the angle by the wall's own deflection
  double opposite_order_fraction = 0.25; // in [0, 1]. Default 0.25; the paper's protocol is 1
  int links_per_agent = 4;               // >= 2

  bool operator==(const AgentsDesign&) const = default;
};

// Joint servo, shared by "follow" and "agents": power to the spring that reduces the angle error,
// P = clamp(kp e + ki integral(e), 0, max_power_W), the antagonist unpowered.
struct ControllerDesign {
  ControllerType type = ControllerType::Follow;
  // W/rad. Default 5: a 10 degree error asks for 0.87 W, near the 1 W saturation.
  double kp_W_per_rad = 5.0;
  // W/(rad s). Default 10: integral time kp/ki = 0.5 s, the paper's response scale.
  double ki_W_per_rad_s = 10.0;
  AgentsDesign agents;

  bool operator==(const ControllerDesign&) const = default;
};

// The insertion carriage: a prismatic base along the entry tangent, driven at a set speed.
struct BaseDesign {
  double insertion_speed_mm_per_s = 5.0;  // finite; negative withdraws. Default 5 mm/s
  // Force above which the drive stalls instead of pushing on, N (> 0). Default 2: a safety limit
  // of the order of manual catheter push forces.
  double max_insertion_force_N = 2.0;

  bool operator==(const BaseDesign&) const = default;
};

struct ChainDesign {
  std::string name;         // free text identifying the design
  std::string description;  // free text: where the values come from
  LinkDesign links;
  JointDesign joints;
  SmaDesign sma;
  ContactDesign contact;
  ControllerDesign controller;
  BaseDesign base;

  int link_count() const { return static_cast<int>(links.lengths_mm.size()); }
  bool operator==(const ChainDesign&) const = default;
};

// Axis of joint i (1-based, i in [1, link_count()]) under the design's pattern.
JointAxis joint_axis(const ChainDesign& design, int joint);
// Sum of the link lengths, mm.
double chain_length_mm(const ChainDesign& design);
// Wire mass of one spring, mg: wire_mass_mg if set, else density * (pi d^2 / 4) * (pi D n).
double sma_wire_mass_mg(const SmaDesign& sma);

// Throws FormatError(where, <JSON path>, ...) on the first value out of its physical range:
// "design.json: sma.A_f_C: must exceed sma.A_s_C (got 45 <= 50)". Every number must be finite.
void validate_chain_design(const ChainDesign& design, std::string_view where);

// Parses and validates. `where` names the source in errors ("design.json: links.lengths_mm[3]:
// expected a number", "design.json: sma.Af_C: unknown key").
ChainDesign parse_chain_design(std::string_view json_text, std::string_view where);
// JSON text with every field written out (defaults included), keys in the order above.
std::string to_json_text(const ChainDesign& design);

// Reads (files up to 16 MiB) and parses; errors name the file.
ChainDesign read_chain_design(const std::filesystem::path& path);
// Validates, then writes atomically (temporary name, then rename).
void write_chain_design(const std::filesystem::path& path, const ChainDesign& design);

}  // namespace endoproto
