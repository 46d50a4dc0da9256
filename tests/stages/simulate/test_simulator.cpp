// The Simulation loop: SMA torque sign, servo, contact settling, drive, divergence, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>

#include "stages/simulate/simulator.hpp"
#include "tests/support/allocation_counter.hpp"
#include "tests/support/plane_grid.hpp"

using namespace endoproto;
using namespace endoproto::sim;

using endoproto::testing::allocation_count;

namespace {

ChainDesign design(int links) {
  ChainDesign d;
  d.links.lengths_mm.assign(static_cast<size_t>(links), 10.0);
  return d;
}

// phi = -z (mm): tissue below the plane z = 0, lumen above.
DistanceGrid floor_grid(std::int64_t nz = 41) {
  return endoproto::testing::plane_grid(-Eigen::Vector3d::UnitZ(), 0.0, {21, 21, nz}, {1.0, 1.0, 1.0}, {-10, -10, -10});
}

}  // namespace

TEST(Simulator, HeatingSpringOneBendsThePositiveWayAndTheServoHoldsTheOrder) {
  SimulationModel m = model_from_design(design(1));
  SimulationOptions o;
  Simulation sim(m, o);
  Eigen::VectorXd orders = Eigen::VectorXd::Zero(2);
  orders[1] = 5.0 * std::numbers::pi / 180.0;
  sim.set_joint_orders(orders);
  sim.step();
  // A positive error powers spring 1 only, saturated at P_max (kp e = 0.44 W < 1 W: not here).
  EXPECT_GT(sim.power_W(1, 1), 0.0);
  EXPECT_EQ(sim.power_W(1, 2), 0.0);
  for (int k = 0; k < 40000; ++k) sim.step();  // 4 s
  // Truth: the order; tolerance 0.3 degree (the servo's integral has not fully converged).
  EXPECT_NEAR(sim.q()[1] * 180.0 / std::numbers::pi, 5.0, 0.3);
  EXPECT_LT(sim.martensite_fraction(1, 1), 1.0);  // spring 1 partly austenitic
  // Spring 1 must be the more austenitic one: it holds the positive angle.
  EXPECT_LT(sim.martensite_fraction(1, 1), sim.martensite_fraction(1, 2));
  EXPECT_GT(sim.sma_energy_J(), 0.0);
  EXPECT_EQ(sim.steps(), 40001);
}

TEST(Simulator, StaticSmaTorqueIsLeverArmTimesForceDifference) {
  // Fully austenitic spring 1 (held hot), spring 2 martensitic and slack: the joint settles where
  // the sheath balances a k_A (prestrain - a theta): theta = a k_A p / (k_s + a^2 k_A).
  ChainDesign d = design(1);
  d.joints.damping_Nmms_per_rad = 0.05;
  SimulationModel m = model_from_design(d);
  SimulationOptions o;
  Simulation sim(m, o);
  Eigen::VectorXd orders = Eigen::VectorXd::Zero(2);
  orders[1] = 1.0;  // unreachable: spring 1 stays saturated, heated through A_f
  sim.set_joint_orders(orders);
  for (int k = 0; k < 50000; ++k) sim.step();
  const SmaJointParams& s = m.sma[1];
  ASSERT_GT(sim.temperature_C(1, 1), s.spring.A_f_C);
  const double kA = s.spring.stiffness_N_m(0.0);
  const double a = s.lever_arm_m, p = s.prestrain_m;
  const double expected = a * kA * p / (m.joints[1].stiffness_Nm_rad + a * a * kA);
  EXPECT_NEAR(sim.q()[1], expected, 1e-6 * expected + 1e-9);
  EXPECT_NEAR(sim.martensite_fraction(1, 1), 0.0, 1e-12);
}

// One link standing on its tip on the floor z = 0, the base prismatic joint vertical and free:
// the weight of carriage and link rests on the tip's rim and centre points, all at one depth:
// delta = (m_carriage + m_link) g / (n k). Integrated for 1 s; truth m g / k, tolerance 1 % (the
// issue's figure), reached with the grid exact for a plane.
static void check_settles_on_the_floor(Integrator integrator, double dt_s) {
  ChainDesign d = design(1);
  d.contact.friction_coefficient = 0.0;
  SimulationModel m = model_from_design(d);
  m.chain.base_rotation = Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()).toRotationMatrix();
  m.chain.base_position_m = Vec3(0, 0, 0.0102);  // tip 0.2 mm above the floor
  const DistanceGrid grid = floor_grid();
  SimulationOptions o;
  o.grid = &grid;
  o.base = BaseDrive::Force;
  o.insertion_force_N = 0.0;
  o.gravity_world = Vec3(0, 0, -9.81);
  o.integrator = integrator;
  o.dt_s = dt_s;
  Simulation sim(m, o);
  for (long k = 0, n = std::lround(1.0 / dt_s); k <= n; ++k) sim.step();
  const int n_points = m.points_per_ring + 1;
  const double weight = (m.chain.mass_kg[0] + m.chain.mass_kg[1]) * 9.81;
  const double expected = weight / (n_points * m.contact.stiffness_N_m);
  EXPECT_EQ(sim.contact().active_points, n_points);
  EXPECT_NEAR(sim.contact().max_penetration_m, expected, 0.01 * expected);
  EXPECT_NEAR(sim.contact().total_normal_force_N, weight, 0.01 * weight);
}

TEST(Simulator, LinkOnAWallUnderGravitySettlesAtWeightOverStiffness) {
  check_settles_on_the_floor(Integrator::RK4, 1e-5);
}

TEST(Simulator, ImplicitStepSettlesOnTheWallAtWeightOverStiffnessWithLargeSteps) {
  // The same equilibrium from the linearly implicit step at 1 ms, over twenty times the
  // explicit schemes' stable step for this contact.
  ASSERT_GT(1e-3, 20 * stable_time_step(model_from_design(design(1)), true, Integrator::RK4));
  check_settles_on_the_floor(Integrator::Implicit, 1e-3);
}

TEST(Simulator, PrescribedInsertionRampsToTheSpeedAndReportsTheDriveForce) {
  SimulationModel m = model_from_design(design(3));
  SimulationOptions o;
  o.base = BaseDrive::Speed;
  o.insertion_speed_m_s = 5e-3;
  o.insertion_ramp_s = 0.05;
  Simulation sim(m, o);
  for (int k = 0; k < 250; ++k) sim.step();  // mid-ramp, t = 0.025 s: accelerating
  double mass = 0.0;
  for (double x : m.chain.mass_kg) mass += x;
  // Straight chain, no gravity: F = M a with a = v pi / (2 T) sin(pi t / T) at t = 0.025 s.
  const double a_mid = 5e-3 * std::numbers::pi / (2 * 0.05) * std::sin(std::numbers::pi * 0.0249 / 0.05);
  EXPECT_NEAR(sim.drive_force_N(), mass * a_mid, 1e-3 * mass * a_mid);
  for (int k = 0; k < 1750; ++k) sim.step();  // t = 0.2 s
  EXPECT_NEAR(sim.qd()[0], 5e-3, 1e-12);
  // s = v (t - T/2) after the half-cosine ramp; RK4 integrates it to round-off.
  EXPECT_NEAR(sim.q()[0], 5e-3 * (0.2 - 0.025), 1e-9);
}

TEST(Simulator, StallsWhenTheDriveForceExceedsItsLimit) {
  SimulationModel m = model_from_design(design(2));
  SimulationOptions o;
  o.base = BaseDrive::Speed;
  o.insertion_speed_m_s = 5e-3;
  o.max_insertion_force_N = 1e-6;  // below the ramp's inertial force
  Simulation sim(m, o);
  for (int k = 0; k < 3000; ++k) sim.step();
  EXPECT_TRUE(sim.stalled());
  EXPECT_GT(sim.stall_time_s(), 0.0);
  EXPECT_NEAR(sim.qd()[0], 0.0, 1e-12);  // the speed ramped back to zero
}

TEST(Simulator, DivergenceNamesTimeLinkAndCause) {
  // A wall 1 mm into the chain's side at t = 0: penetration (1 mm) is below the radius 1.5 mm,
  // but a wall 2 mm in is deeper than the link radius and must stop the run at once.
  SimulationModel m = model_from_design(design(2));
  m.chain.base_rotation = Eigen::AngleAxisd(0.5 * std::numbers::pi, Vec3::UnitY()).toRotationMatrix();
  m.chain.base_position_m = Vec3(-0.005, 0, -0.0005);  // lying along x, 0.5 mm below the floor
  const DistanceGrid grid = floor_grid();
  SimulationOptions o;
  o.grid = &grid;
  Simulation sim(m, o);
  try {
    sim.step();
    FAIL() << "no divergence";
  } catch (const SimulationError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t = 0"), std::string::npos) << what;
    EXPECT_NE(what.find("link"), std::string::npos) << what;
    EXPECT_NE(what.find("penetration"), std::string::npos) << what;
    EXPECT_GE(e.link(), 1);
  }
  // Non-finite state: a NaN velocity is caught after the step that meets it.
  SimulationModel free_model = model_from_design(design(2));
  Simulation sim2(free_model, SimulationOptions{});
  Eigen::VectorXd q = Eigen::VectorXd::Zero(3), qd = Eigen::VectorXd::Zero(3);
  qd[2] = std::nan("");
  sim2.set_state(q, qd);
  EXPECT_THROW(sim2.step(), SimulationError);
}

// The chain stands up from the floor, its base just inside it, within a grid 190 mm tall,
// pushed at 1 mm/s with every joint ordered 0.1 rad; `steps` steps after the first one. Returns
// the allocations those steps made.
static long allocations_of_a_push(Integrator integrator, double dt_s, int steps,
                                  std::unique_ptr<Simulation>* out = nullptr) {
  static const DistanceGrid grid = floor_grid(201);
  SimulationModel m = model_from_design(design(15));
  m.chain.base_position_m = Vec3(0, 0, -0.0002);
  SimulationOptions o;
  o.grid = &grid;
  o.base = BaseDrive::Speed;
  o.insertion_speed_m_s = 1e-3;
  o.gravity_world = Vec3(0, 0, -9.81);
  o.integrator = integrator;
  if (dt_s > 0) o.dt_s = dt_s;
  auto sim = std::make_unique<Simulation>(m, o);
  sim->set_joint_orders(Eigen::VectorXd::Constant(16, 0.1));
  sim->step();
  const long before = allocation_count();
  for (int k = 0; k < steps; ++k) sim->step();
  const long made = allocation_count() - before;
  if (out) *out = std::move(sim);
  return made;
}

TEST(Simulator, StepAllocatesNothing) {
  EXPECT_EQ(allocations_of_a_push(Integrator::RK4, 0.0, 200), 0);
}

TEST(Simulator, ImplicitStepFollowsThePrescribedSpeedAndAllocatesNothing) {
  std::unique_ptr<Simulation> sim;
  EXPECT_EQ(allocations_of_a_push(Integrator::Implicit, 1e-3, 200, &sim), 0);
  // After the 50 ms ramp the carriage moves at the commanded speed exactly: its velocity is
  // imposed at the end of every step.
  EXPECT_NEAR(sim->qd()[0], 1e-3, 1e-15);
  EXPECT_TRUE(std::isfinite(sim->drive_force_N()));
}
