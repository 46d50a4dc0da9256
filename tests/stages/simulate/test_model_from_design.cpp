// ChainDesign (design-file units) -> SimulationModel (SI), checked against hand conversions.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/error.hpp"
#include "stages/simulate/model_from_design.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {
ChainDesign three_links() {
  ChainDesign d;
  d.links.lengths_mm = {10.0, 8.0, 6.0};
  d.links.diameter_mm = 3.0;
  d.links.inner_diameter_mm = 2.0;
  d.links.density_kg_m3 = 2700.0;
  return d;
}
}  // namespace

TEST(ModelFromDesign, LinksAreHollowCylindersInMetres) {
  const SimulationModel m = model_from_design(three_links());
  ASSERT_EQ(m.chain.n_links, 3);
  EXPECT_DOUBLE_EQ(m.chain.link_radius_m, 1.5e-3);
  EXPECT_NEAR(m.chain.length_m[2], 8e-3, 1e-15);
  // Truth: rho pi (r^2 - r_i^2) L for the 8 mm tube, and Izz = m (r^2 + r_i^2) / 2.
  const double mass = 2700.0 * std::numbers::pi * (1.5e-3 * 1.5e-3 - 1e-3 * 1e-3) * 8e-3;
  EXPECT_NEAR(m.chain.mass_kg[2], mass, 1e-15);
  EXPECT_NEAR(m.chain.inertia_com[2](2, 2), mass * (1.5e-3 * 1.5e-3 + 1e-6) / 2, 1e-18);
  EXPECT_NEAR(m.chain.com_m[2].z(), 4e-3, 1e-15);
  EXPECT_EQ(m.chain.axis[1], sim::JointAxis::X);
  EXPECT_EQ(m.chain.axis[2], sim::JointAxis::Y);
  EXPECT_EQ(m.chain.axis[3], sim::JointAxis::X);
}

TEST(ModelFromDesign, ExplicitAxisPatternIsKept) {
  ChainDesign d = three_links();
  d.joints.axis_pattern = AxisPattern::Explicit;
  d.joints.axes = {endoproto::JointAxis::Y, endoproto::JointAxis::Y, endoproto::JointAxis::X};
  const SimulationModel m = model_from_design(d);
  EXPECT_EQ(m.chain.axis[1], sim::JointAxis::Y);
  EXPECT_EQ(m.chain.axis[2], sim::JointAxis::Y);
  EXPECT_EQ(m.chain.axis[3], sim::JointAxis::X);
}

TEST(ModelFromDesign, JointAndSmaUnitsConvertToSi) {
  ChainDesign d = three_links();
  d.joints.stiffness_Nmm_per_rad = 0.5;
  d.joints.damping_Nmms_per_rad = 0.01;
  d.joints.limit_deg = 30.0;
  d.joints.limit_stiffness_Nmm_per_rad = 50.0;
  const SimulationModel m = model_from_design(d);
  ASSERT_EQ(m.joints.size(), 4u);
  EXPECT_NEAR(m.joints[1].stiffness_Nm_rad, 5e-4, 1e-18);  // 0.5 N mm/rad = 5e-4 N m/rad
  EXPECT_NEAR(m.joints[3].damping_Nms_rad, 1e-5, 1e-18);
  EXPECT_NEAR(m.joints[2].limit_rad, std::numbers::pi / 6, 1e-15);
  EXPECT_NEAR(m.joints[2].limit_stiffness_Nm_rad, 0.05, 1e-15);

  const SmaJointParams& s = m.sma[2];
  EXPECT_NEAR(s.lever_arm_m, 1e-3, 1e-18);
  EXPECT_NEAR(s.prestrain_m, 1e-3, 1e-18);
  EXPECT_NEAR(s.spring.wire_diameter_m, 0.15e-3, 1e-18);
  EXPECT_NEAR(s.spring.coil_diameter_m, 1e-3, 1e-18);
  EXPECT_NEAR(s.spring.G_austenite_Pa, 22e9, 1e-3);
  EXPECT_NEAR(s.spring.residual_extension_m, 2e-3, 1e-18);
  EXPECT_EQ(s.spring.A_f_C, 78.0);
  EXPECT_EQ(s.spring.latent_heat_J_kg, 24200.0);
  // The default spring's wire: 6450 kg/m^3 * pi/4 (0.15 mm)^2 * pi * 1 mm * 10 = 3.58 mg.
  EXPECT_NEAR(s.spring.wire_mass_kg(), 6450.0 * std::numbers::pi * 0.25 * 0.15e-3 * 0.15e-3 *
                                           std::numbers::pi * 1e-3 * 10.0, 1e-15);
  EXPECT_NEAR(s.spring.wire_mass_kg() * 1e6, sma_wire_mass_mg(d.sma), 1e-9);
}

TEST(ModelFromDesign, StatedWireMassSetsTheHeatCapacity) {
  ChainDesign d = three_links();
  d.sma.wire_mass_mg = 5.0;
  const SimulationModel m = model_from_design(d);
  EXPECT_NEAR(m.sma[1].spring.wire_mass_kg(), 5e-6, 1e-15);
  EXPECT_NEAR(m.sma[1].spring.heat_capacity_J_K(), 5e-6 * 837.0, 1e-15);
}

TEST(ModelFromDesign, ContactAndControllerUnitsConvertToSi) {
  ChainDesign d = three_links();
  const SimulationModel kv = model_from_design(d);
  EXPECT_EQ(kv.contact.law, ContactLaw::KelvinVoigt);
  EXPECT_NEAR(kv.contact.stiffness_N_m, 500.0, 1e-12);   // 0.5 N/mm
  EXPECT_NEAR(kv.contact.damping_Ns_m, 0.5, 1e-12);      // 0.0005 N s/mm
  EXPECT_NEAR(kv.contact.friction_regularisation_m_s, 1e-3, 1e-18);  // 1 mm/s
  EXPECT_EQ(kv.rings_per_link, 3);
  EXPECT_EQ(kv.points_per_ring, 8);
  EXPECT_EQ(kv.agents.yield_gain, 1.0);
  EXPECT_EQ(kv.agents.opposite_order_fraction, 0.25);
  EXPECT_NEAR(kv.insertion_speed_m_s, 5e-3, 1e-15);

  d.contact.model = ContactModel::HuntCrossley;
  d.contact.hunt_crossley_exponent = 1.5;
  const SimulationModel hc = model_from_design(d);
  // Same force at 1 mm depth: k (1 mm) = k_SI (1e-3 m)^1.5.
  const double f_design = 0.5 * 1.0;
  EXPECT_NEAR(hc.contact.stiffness_N_m * std::pow(1e-3, 1.5), f_design, 1e-12);
  EXPECT_NEAR(hc.contact.hunt_crossley_alpha_s_m, 0.2, 1e-12);
}

TEST(ModelFromDesign, InvalidDesignIsRefusedWithItsField) {
  ChainDesign d = three_links();
  d.links.lengths_mm[1] = -2.0;
  try {
    model_from_design(d, "bad.json");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("links.lengths_mm"), std::string::npos) << e.what();
  }
  d = three_links();
  d.sma.max_power_W = std::nan("");
  EXPECT_THROW(model_from_design(d, "nan.json"), FormatError);
}
