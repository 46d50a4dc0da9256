// Quiet steps of the implicit integrator (SimulationOptions::quiet_step_s, Simulation::advance):
// the contact's clearance bound against the exact distance to a plane and to the introducer's
// bore, long steps only away from walls, and the same motion as fixed steps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "stages/simulate/contact.hpp"
#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/simulator.hpp"
#include "tests/support/plane_grid.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

// phi(x) = x - wall_mm: the lumen is x < wall; exact in both interpolants, so the distance of a
// point to the wall is wall - x.
DistanceGrid plane_grid(double wall_mm) {
  return endoproto::testing::plane_grid(Eigen::Vector3d::UnitX(), wall_mm, {81, 41, 81}, {0.5, 1.0, 1.0}, {-20, -20, -20});
}

ChainDesign design(int links) {
  ChainDesign d;
  d.links.lengths_mm.assign(static_cast<size_t>(links), 6.0);
  d.links.diameter_mm = 3.0;
  return d;
}

double deg(double rad) { return rad * 180.0 / std::numbers::pi; }

}  // namespace

TEST(QuietSteps, ClearanceIsALowerBoundOfTheDistanceToTheWall) {
  // Three 6 mm links of radius 1.5 mm, their base placed at random (seeded) in front of the
  // plane x = 8 mm, joints at random within 40 degrees; the cache carried from pose to pose as
  // in a run. Truth: the smallest wall - x over the interaction points. The clearance never
  // exceeds it (tolerance 1e-12 m: rounding); where no point touches and the truth exceeds
  // 2 mm (the ring spheres' radius, the margin and a ring's spacing), it is positive: the
  // broad phase proved it.
  const ChainModel m = make_cylinder_chain({0.006, 0.006, 0.006}, 0.0015, 0.0, 1100, 0.001);
  const DistanceGrid grid = plane_grid(8.0);
  const auto pts = make_interaction_points(m, 2, 8);
  ContactParams params;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ChainData d(m);
  ContactSummary s;
  ContactCache cache;
  int proved = 0, touching = 0;
  for (int trial = 0; trial < 400; ++trial) {
    ChainModel mm = m;
    mm.base_position_m = Vec3(-0.004 + 0.008 * u(rng), 0.002 * u(rng), 0.002 * u(rng));
    mm.base_rotation = Eigen::AngleAxisd(0.5 * std::numbers::pi * (1.0 + u(rng)), Vec3::UnitY()).toRotationMatrix();
    Eigen::VectorXd q(4), qd = Eigen::VectorXd::Zero(4);
    q << 0.0, 0.7 * u(rng), 0.7 * u(rng), 0.7 * u(rng);
    forward_kinematics(mm, d, q, qd);
    for (auto& f : d.f_ext) f.setZero();
    accumulate_contact_forces(mm, d, grid, pts, params, s, &cache);
    double truth = 1e9;
    for (const InteractionPoint& p : pts)
      truth = std::min(truth, 0.008 - (d.world_p[p.body] + d.world_R[p.body] * p.local_m).x());
    ASSERT_LE(s.clearance_m, std::max(0.0, truth) + 1e-12) << "trial " << trial;
    if (s.active_points > 0) {
      ++touching;
      EXPECT_EQ(s.clearance_m, 0.0);
    }
    if (truth > 0.002) {
      EXPECT_GT(s.clearance_m, 0.0) << "trial " << trial;
      ++proved;
    }
  }
  EXPECT_GT(proved, 50);
  EXPECT_GT(touching, 20);
}

TEST(QuietSteps, ClearanceInTheIntroducerIsTheBorePlay) {
  // One link on the bore's axis wholly behind the entry plane (z = 40 mm), the grid's wall far
  // away: the clearance is the bore's play, bore radius - link radius (0.25 mm), to 1e-12 m.
  // Offset by 0.1 mm from the axis, it is 0.15 mm.
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  const DistanceGrid grid = plane_grid(15.0);
  ContactParams params;
  params.entry_point_m = Vec3(0, 0, 0.04);
  params.entry_direction = Vec3::UnitZ();
  params.introducer_radius_m = 0.00175;
  const auto pts = make_interaction_points(m, 3, 8);
  ChainData d(m);
  ContactSummary s;
  for (const double offset : {0.0, 0.0001}) {
    m.base_position_m = Vec3(offset, 0, 0);
    forward_kinematics(m, d, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(2));
    for (auto& f : d.f_ext) f.setZero();
    accumulate_contact_forces(m, d, grid, pts, params, s);
    EXPECT_NEAR(s.clearance_m, 0.00025 - offset, 1e-12);
  }
}

TEST(QuietSteps, AdvanceTakesOneStepUnlessAllowedAndNeverMoreThanAsked) {
  SimulationModel m = model_from_design(design(4));
  SimulationOptions o;
  o.integrator = Integrator::Implicit;
  o.dt_s = 5e-4;
  o.base = BaseDrive::Speed;
  o.insertion_speed_m_s = 0.02;
  {
    Simulation sim(m, o);  // quiet_step_s = 0: every step is dt
    for (int k = 0; k < 50; ++k) EXPECT_EQ(sim.advance(8), 1);
  }
  o.quiet_step_s = 4e-3;
  Simulation sim(m, o);
  int longest = 0;
  for (int k = 0; k < 200; ++k) {
    const int n = sim.advance(3);
    EXPECT_GE(n, 1);
    EXPECT_LE(n, 3);
    longest = std::max(longest, n);
  }
  EXPECT_EQ(longest, 3);
  for (int k = 0; k < 50; ++k) EXPECT_LE(sim.advance(100), 8);
  // RK4 never takes a quiet step.
  o.integrator = Integrator::RK4;
  o.dt_s = 1e-5;
  Simulation rk(m, o);
  for (int k = 0; k < 20; ++k) EXPECT_EQ(rk.advance(8), 1);
}

TEST(QuietSteps, AReleasedChainRelaxesAsWithFixedSteps) {
  // Five links bent 10 degrees at every joint and released, no contact, no power: the sheath
  // and the martensitic springs bring them back. Once the fast modes have died out, the
  // accelerations change slowly and long steps (up to 8 dt) are taken. Truth: RK4 at its
  // stable step. The implicit scheme at fixed steps of dt is off by e_fixed (the largest joint
  // angle error over 2 s, sampled every 10 ms); with quiet steps it may be off by at most
  // 1.5 e_fixed + 0.005 degree.
  SimulationModel m = model_from_design(design(5));
  SimulationOptions o;
  o.integrator = Integrator::RK4;
  o.dt_s = 5e-4 / std::ceil(5e-4 / stable_time_step(m, false, Integrator::RK4));
  Simulation truth(m, o);
  o.integrator = Integrator::Implicit;
  o.dt_s = 5e-4;
  Simulation fixed(m, o);
  o.quiet_step_s = 4e-3;
  Simulation quiet(m, o);
  Eigen::VectorXd q = Eigen::VectorXd::Constant(6, 10.0 * std::numbers::pi / 180.0);
  q[0] = 0.0;
  for (Simulation* s : {&truth, &fixed, &quiet}) s->set_state(q, Eigen::VectorXd::Zero(6));
  const int every = 20, total = 4000;
  long steps = 0;
  double e_quiet = 0.0, e_fixed = 0.0, moved = 0.0;
  for (int k = 0; k < total;) {
    const int next = (k / every + 1) * every;
    k += quiet.advance(next - k);
    ++steps;
    while (fixed.steps() < k) fixed.step();
    if (k % every == 0) {
      while (truth.time_s() < quiet.time_s() - 0.5 * truth.options().dt_s) truth.step();
      ASSERT_NEAR(quiet.time_s(), fixed.time_s(), 1e-12);
      ASSERT_NEAR(truth.time_s(), fixed.time_s(), 1e-9);
      for (int j = 1; j <= 5; ++j) {
        e_quiet = std::max(e_quiet, std::abs(deg(quiet.q()[j] - truth.q()[j])));
        e_fixed = std::max(e_fixed, std::abs(deg(fixed.q()[j] - truth.q()[j])));
        moved = std::max(moved, std::abs(deg(truth.q()[j] - q[j])));
      }
    }
  }
  std::printf("released chain: fixed %.4f deg, quiet %.4f deg off RK4; %ld steps for %d\n", e_fixed, e_quiet,
              steps, total);
  EXPECT_GT(moved, 1.0) << "the chain relaxes";
  EXPECT_LE(e_quiet, 1.5 * e_fixed + 0.005);
  EXPECT_LT(steps, total / 2) << "long steps were taken";
}

TEST(QuietSteps, AServoedJointStepsEveryDt) {
  // The servo is a digital controller sampled every step: while any joint is driven, no long
  // step; once the chain is passive again, long steps resume.
  SimulationModel m = model_from_design(design(3));
  SimulationOptions o;
  o.integrator = Integrator::Implicit;
  o.dt_s = 5e-4;
  o.quiet_step_s = 4e-3;
  Simulation sim(m, o);
  Eigen::VectorXd orders = Eigen::VectorXd::Zero(4);
  sim.set_joint_orders(orders, {0, 0, 1, 0});
  for (int k = 0; k < 400; ++k) ASSERT_EQ(sim.advance(8), 1);
  sim.set_passive();
  int longest = 1;
  for (int k = 0; k < 400; ++k) longest = std::max(longest, sim.advance(8));
  EXPECT_EQ(longest, 8);
}

TEST(QuietSteps, APushTowardsAWallReachesItInShortSteps) {
  // One link, pushed along +x at 20 mm/s towards the plane x = 8 mm from 2 mm away (its tip at
  // x = 6 mm): quiet steps of up to 8 dt while it is far, then dt ones as it nears the wall, so
  // the tip meets it within one short step: the first contact's depth is at most the push over
  // dt (10 um), and from there to the end the run is the fixed-step run's: the deepest
  // penetration within 1 %.
  ChainDesign dsg = design(1);
  dsg.contact.friction_coefficient = 0.0;
  SimulationModel m = model_from_design(dsg);
  m.chain.base_rotation = Eigen::AngleAxisd(0.5 * std::numbers::pi, Vec3::UnitY()).toRotationMatrix();
  m.chain.base_position_m = Vec3(0.0, 0, 0);
  const DistanceGrid grid = plane_grid(8.0);
  SimulationOptions o;
  o.grid = &grid;
  o.integrator = Integrator::Implicit;
  o.dt_s = 5e-4;
  o.base = BaseDrive::Speed;
  o.insertion_speed_m_s = 0.02;
  o.insertion_ramp_s = 0.0;
  o.max_insertion_force_N = 0.05;  // the drive stalls against the wall
  auto run = [&](double quiet_step, double* first_depth, long* long_steps) {
    o.quiet_step_s = quiet_step;
    Simulation sim(m, o);
    double deepest = 0.0;
    *first_depth = -1.0;
    *long_steps = 0;
    for (int k = 0; k < 400;) {
      const int n = sim.advance(400 - k);
      k += n;
      if (n > 1) ++*long_steps;
      const double pen = sim.contact().max_penetration_m;
      if (pen > 0.0 && *first_depth < 0.0) *first_depth = pen;
      if (pen > 0.0) {
        EXPECT_EQ(n, 1) << "a long step in contact";
      }
      deepest = std::max(deepest, pen);
    }
    return deepest;
  };
  double first_fixed = 0.0, first_quiet = 0.0;
  long long_fixed = 0, long_quiet = 0;
  const double deepest_fixed = run(0.0, &first_fixed, &long_fixed);
  const double deepest_quiet = run(4e-3, &first_quiet, &long_quiet);
  EXPECT_EQ(long_fixed, 0);
  EXPECT_GT(long_quiet, 5);
  ASSERT_GT(first_quiet, 0.0);
  EXPECT_LE(first_quiet, 0.02 * 5e-4 * 1.001);
  EXPECT_NEAR(deepest_quiet, deepest_fixed, 0.01 * deepest_fixed);
}
