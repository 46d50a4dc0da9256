// Moving ducts against their truths: a breathing wall pressing on a chain held still gives the
// static contact law at the relative depth and speed; a pulsating tube's field is the tube
// scaled about its axis; a grid sequence is each frame's own field at the frame's time; a
// motion of zero amplitude gives the still duct's run to the last bit.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/centreline.hpp"
#include "stages/simulate/contact.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/moving_wall.hpp"
#include "tests/support/plane_grid.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

// phi(x) = x - wall_mm on a 0.5 mm grid from -10 mm: with wall_mm a multiple of 0.25 every voxel
// value is exact in float32, so both interpolants give the plane to double rounding.
DistanceGrid plane_x(double wall_mm) {
  return endoproto::testing::plane_grid(Eigen::Vector3d::UnitX(), wall_mm, {41, 41, 61}, {0.5, 0.5, 0.5}, {-10, -10, -5});
}

// A straight centreline along z at (0, 0) with radius r_mm, z in [z0, z1] mm.
Centreline axis_centreline(double r_mm, double z0, double z1) {
  Centreline c;
  CentrelineBranch b;
  for (double z = z0; z <= z1 + 1e-9; z += 1.0) {
    CentrelinePoint p;
    p.position_mm = Eigen::Vector3d(0, 0, z);
    p.radius_mm = r_mm;
    p.arc_mm = z - z0;
    p.tangent = Eigen::Vector3d::UnitZ();
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  build_nodes(c);
  return c;
}

// phi = hypot(x, y) - r_mm, the tube about z.
DistanceGrid tube_z(double r_mm) {
  DistanceGrid g;
  g.geometry.size = {41, 41, 41};
  g.geometry.spacing_mm = {0.5, 0.5, 0.5};
  g.geometry.origin_mm = {-10, -10, -10};
  g.distance_mm.resize(static_cast<std::size_t>(g.geometry.voxel_count()));
  for (std::int64_t k = 0; k < 41; ++k)
    for (std::int64_t j = 0; j < 41; ++j)
      for (std::int64_t i = 0; i < 41; ++i) {
        const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        g.distance_mm[static_cast<std::size_t>(g.geometry.linear_index(i, j, k))] =
            static_cast<float>(std::hypot(p.x(), p.y()) - r_mm);
      }
  return g;
}

}  // namespace

TEST(MovingWall, BreathingWallOnAStillChainGivesTheStaticLawAtTheRelativeDepthAndSpeed) {
  // One link along z at x = 0, radius 1.5 mm, held still; the wall at x = 1.25 mm breathes along
  // (1, 0, 1)/sqrt(2) by 0.1 mm over 0.8 s: the two points facing +x (ring and tip rim, at
  // x = 1.5 mm) sink into it by 0.25 mm - o_x(t), and the wall sweeps past them at o'(t).
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  ChainData d(m);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(2), qd = Eigen::VectorXd::Zero(2);
  forward_kinematics(m, d, q, qd);
  const DistanceGrid grid = plane_x(1.25);
  const Centreline cl = axis_centreline(1.0, -4, 20);
  DuctMotion motion;
  motion.breathing = BreathingMotion{Eigen::Vector3d(1, 0, 1).normalized(), 0.1, 0.8, 0.3, 0.0};
  const MovingWall wall(motion, grid, cl);
  const auto pts = make_interaction_points(m, 1, 4);
  for (const ContactLaw law : {ContactLaw::KelvinVoigt, ContactLaw::HuntCrossley}) {
    ContactParams params;  // the defaults: Catmull-Rom narrow phase, broad phase, friction 0.1
    params.law = law;
    for (double t : {0.0, 0.13, 0.37, 0.61}) {
      const WallAtTime w{&wall, wall.at(t)};
      for (auto& f : d.f_ext) f.setZero();
      ContactSummary s;
      accumulate_contact_forces(m, d, grid, pts, params, s, nullptr, &w);
      const Eigen::Vector3d o_m = w.state.offset_mm * 1e-3, u_m_s = w.state.velocity_mm_s * 1e-3;
      const double delta = 0.25e-3 - o_m.x();  // relative depth, m
      const double delta_dot = -u_m_s.x();     // the point still, the wall coming at it
      const double fn = law == ContactLaw::KelvinVoigt
                            ? params.stiffness_N_m * delta + params.damping_Ns_m * delta_dot
                            : params.stiffness_N_m * std::pow(delta, params.hunt_crossley_exponent) *
                                  (1.0 + 1.5 * params.hunt_crossley_alpha_s_m * delta_dot);
      ASSERT_GT(fn, 0.0);
      EXPECT_EQ(s.active_points, 2) << t;
      // Truth: the static law at the relative depth and speed, to 1e-9 N (the plane is exact).
      EXPECT_NEAR(s.total_normal_force_N, 2.0 * fn, 1e-9) << t;
      EXPECT_NEAR(s.max_penetration_m, delta, 1e-12) << t;
      // Friction against the wall's tangential sweep (along z): mu fn v_t / sqrt(v_t^2 + eps^2)
      // with v_t = -u_z, the point's velocity relative to the wall.
      const double vt = -u_m_s.z(), eps = params.friction_regularisation_m_s;
      const double ft = -params.friction_coefficient * 2.0 * fn * vt / std::sqrt(vt * vt + eps * eps);
      const Vec6& f = d.f_ext[1];  // the body frame is the world's: the link stands along z
      EXPECT_NEAR(f[3], -2.0 * fn, 1e-9) << t;
      EXPECT_NEAR(f[4], 0.0, 1e-12) << t;
      EXPECT_NEAR(f[5], ft, 1e-9) << t;
    }
  }
}

TEST(MovingWall, PulsatingTubeIsTheTubeScaledAboutItsAxis) {
  // Tube of radius 4 mm about z: phi_t(p) = phi(p) - s(t) 4 = hypot(x, y) - 4 (1 + s(t)).
  const double R = 4.0;
  const DistanceGrid grid = tube_z(R);
  const Centreline cl = axis_centreline(R, -9, 9);
  DuctMotion motion;
  motion.pulsation = PulsationMotion{0.08, 1.0, 0.0};
  const MovingWall wall(motion, grid, cl);
  for (double t : {0.1, 0.25, 0.6, 0.9}) {
    const MovingWall::State st = wall.at(t);
    const double s = 0.08 * std::sin(2.0 * std::numbers::pi * t), rate = 0.08 * 2.0 * std::numbers::pi * std::cos(2.0 * std::numbers::pi * t);
    for (double a : {0.0, 0.7, 2.0, 4.1})
      for (double rho : {3.6, 4.0, 4.3}) {
        const Eigen::Vector3d p(rho * std::cos(a), rho * std::sin(a), 1.3);
        const MovingWall::Sample g = wall.sample(st, p, GridInterpolation::CatmullRom);
        const DistanceSample still = grid.sample(p, GridInterpolation::CatmullRom);
        // Exactly the still field less s R (the local radius is the centreline's 4 mm).
        EXPECT_NEAR(g.distance_mm, still.distance_mm - s * R, 1e-6);
        // Against the analytic scaled tube: the Catmull-Rom interpolant of the cone-like field
        // is within 0.02 mm of it at 0.5 mm spacing (curvature 1/4 mm^-1).
        EXPECT_NEAR(g.distance_mm, rho - R * (1.0 + s), 0.02) << t << " " << a << " " << rho;
        // The wall moves radially at s'(t) R.
        const Eigen::Vector3d radial(std::cos(a), std::sin(a), 0.0);
        EXPECT_NEAR((g.wall_velocity_mm_s - rate * R * radial).norm(), 0.0, 0.02 * std::abs(rate) * R + 1e-12);
      }
    EXPECT_NEAR(wall.displacement_mm(st), std::abs(s) * R, 1e-12);
  }
  // The broad phase's bound holds at every time: phi + fraction R >= phi_t.
  for (double t = 0.0; t < 1.0; t += 0.05) {
    const MovingWall::State st = wall.at(t);
    const Eigen::Vector3d p(3.9, 0.2, 0.0);
    EXPECT_GE(wall.broad_distance_mm(st, p) + 1e-9, wall.sample(st, p, GridInterpolation::Trilinear).distance_mm);
  }
}

TEST(MovingWall, APulsationsBroadBoundFollowsTheLocalRadius) {
  // Two tubes in one grid: radius 2 mm about x = -5 and 6 mm about x = +4 (the centreline's
  // branches give each its radius). The bound is phi + fraction R(q): at or above the field at
  // every time, and over the narrow tube fraction 2 mm above phi, not fraction R_max = 6 mm.
  DistanceGrid g;
  g.geometry.size = {57, 33, 21};
  g.geometry.spacing_mm = {0.5, 0.5, 0.5};
  g.geometry.origin_mm = {-14, -8, -5};
  auto phi = [](const Eigen::Vector3d& p) {
    return std::min(std::hypot(p.x() + 5.0, p.y()) - 2.0, std::hypot(p.x() - 4.0, p.y()) - 6.0);
  };
  for (std::int64_t k = 0; k < 21; ++k)
    for (std::int64_t j = 0; j < 33; ++j)
      for (std::int64_t i = 0; i < 57; ++i)
        g.distance_mm.push_back(static_cast<float>(phi(g.geometry.world_from_index(Eigen::Vector3d(double(i), double(j), double(k))))));
  Centreline cl;
  for (const auto& [x, r] : {std::pair{-5.0, 2.0}, std::pair{4.0, 6.0}}) {
    CentrelineBranch b;
    for (double z = -5.0; z <= 5.0 + 1e-9; z += 0.5) {
      CentrelinePoint p;
      p.position_mm = Eigen::Vector3d(x, 0, z);
      p.radius_mm = r;
      p.tangent = Eigen::Vector3d::UnitZ();
      b.points.push_back(p);
    }
    cl.branches.push_back(b);
  }
  build_nodes(cl);
  DuctMotion motion;
  motion.pulsation = PulsationMotion{0.1, 1.0, 0.0};
  const MovingWall wall(motion, g, cl);
  const MovingWall::State any = wall.at(0.0);
  // On the narrow tube's wall and just outside it (x = -5 + 2.2): the bound is phi + 0.1 * 2
  // (to the float rounding of the voxels).
  for (double y : {0.0, 0.3, -0.4}) {
    const Eigen::Vector3d p(-2.8, y, 0.7);
    EXPECT_NEAR(wall.broad_distance_mm(any, p) - g.distance(p, GridInterpolation::Trilinear), 0.1 * 2.0, 1e-5) << y;
  }
  for (double t = 0.0; t < 1.0; t += 0.05) {
    const MovingWall::State st = wall.at(t);
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(-2.8, 0.1, 0.0), Eigen::Vector3d(-7.1, -0.4, 1.0),
                                     Eigen::Vector3d(9.9, 0.3, -2.0), Eigen::Vector3d(4.2, 5.8, 0.5)})
      EXPECT_GE(wall.broad_distance_mm(st, p), wall.sample(st, p, GridInterpolation::Trilinear).distance_mm) << t;
  }
}

TEST(MovingWall, GridSequenceIsEachFramesFieldAtItsTime) {
  // Three planes x = 1, 1.5, 0.75 mm at t = 0, 0.4, 1.0 s, periodic over 1.5 s.
  DuctMotion motion;
  GridSequenceMotion s;
  s.periodic = true;
  s.period_s = 1.5;
  s.time_s = {0.0, 0.4, 1.0};
  const double walls[3] = {1.0, 1.5, 0.75};
  for (double w : walls) s.grids.push_back(plane_x(w));
  s.paths = {"a", "b", "c"};
  motion.grid_sequence = s;
  const DistanceGrid imaged = plane_x(1.0);
  const MovingWall wall(motion, imaged, axis_centreline(1.0, -4, 20));
  const Eigen::Vector3d p(0.8, 0.3, 2.2);
  for (std::size_t f = 0; f < 3; ++f)
    for (GridInterpolation in : {GridInterpolation::Trilinear, GridInterpolation::CatmullRom}) {
      const MovingWall::Sample g = wall.sample(wall.at(s.time_s[f]), p, in);
      const DistanceSample own = motion.grid_sequence->grids[f].sample(p, in);
      EXPECT_EQ(g.distance_mm, own.distance_mm);  // exactly, at the frame's own time
      EXPECT_EQ(g.gradient, own.gradient);
    }
  // Halfway between frames 1 and 2 (t = 0.7): the mean field, the wall moving from 1.5 to 0.75
  // mm in 0.6 s along x.
  MovingWall::Sample g = wall.sample(wall.at(0.7), p, GridInterpolation::CatmullRom);
  EXPECT_NEAR(g.distance_mm, 0.8 - 0.5 * (1.5 + 0.75), 1e-12);
  EXPECT_NEAR((g.wall_velocity_mm_s - Eigen::Vector3d((0.75 - 1.5) / 0.6, 0, 0)).norm(), 0.0, 1e-9);
  // Past the last frame the period wraps onto the first: t = 1.25 halfway from 0.75 back to 1.
  g = wall.sample(wall.at(1.25), p, GridInterpolation::CatmullRom);
  EXPECT_NEAR(g.distance_mm, 0.8 - 0.5 * (0.75 + 1.0), 1e-12);
  // The envelope bounds every blend.
  for (double t = 0.0; t < 3.0; t += 0.07)
    EXPECT_GE(wall.broad_distance_mm(wall.at(t), p) + 1e-12, wall.sample(wall.at(t), p, GridInterpolation::Trilinear).distance_mm);
}

TEST(MovingWall, ZeroAmplitudeMotionGivesTheStillDuctsRunBitForBit) {
  // A bent duct so that the chain meets the wall: a tube about z whose wall a plane cuts,
  // phi = max(tube, plane); the chain pushed passively at 10 mm/s for 1.5 s.
  DistanceGrid grid = tube_z(3.0);
  const DistanceGrid plane = endoproto::testing::plane_grid(Eigen::Vector3d(1, 0, 0.3).normalized(), 0.5,
                                                            {41, 41, 41}, {0.5, 0.5, 0.5}, {-10, -10, -10});
  for (std::size_t v = 0; v < grid.distance_mm.size(); ++v)
    grid.distance_mm[v] = std::max(grid.distance_mm[v], plane.distance_mm[v]);
  const Centreline cl = axis_centreline(2.5, -9, 9);
  ChainDesign design;
  design.links.lengths_mm.assign(3, 4.0);
  design.links.diameter_mm = 2.0;
  SimulationModel model = model_from_design(design, "design");
  DuctEntry entry;
  entry.source_mm = Eigen::Vector3d(0, 0, -9);
  entry.tangent = Eigen::Vector3d::UnitZ();
  entry.longest_path_mm = 18.0;
  place_at_entry(model, entry);
  DuctMotion zero;
  zero.breathing = BreathingMotion{Eigen::Vector3d::UnitX(), 0.0, 1.0, 0.0, 0.0};
  const MovingWall wall(zero, grid, cl);
  auto run = [&](const MovingWall* w) {
    DuctRunOptions o;
    o.sim.grid = &grid;
    o.sim.wall = w;
    o.sim.integrator = Integrator::Implicit;
    o.sim.dt_s = implicit_time_step(model);
    o.sim.quiet_step_s = quiet_time_step(model);
    o.sim.base = BaseDrive::Speed;
    o.sim.insertion_speed_m_s = 0.01;
    o.duration_s = 1.5;
    return run_in_duct(model, cl, entry, o);
  };
  const DuctRunResult still = run(nullptr), moving = run(&wall);
  ASSERT_GT(still.max_contact_force_N, 0.0);  // the run touches the wall
  EXPECT_EQ(still.steps, moving.steps);
  EXPECT_EQ(still.trajectory.time_s, moving.trajectory.time_s);
  EXPECT_EQ(still.trajectory.insertion_mm, moving.trajectory.insertion_mm);
  EXPECT_EQ(still.trajectory.joint_angle_deg, moving.trajectory.joint_angle_deg);
  EXPECT_EQ(still.trajectory.contact_force_N, moving.trajectory.contact_force_N);
  EXPECT_EQ(still.max_contact_force_N, moving.max_contact_force_N);
  EXPECT_FALSE(still.trajectory.moving_wall());
  EXPECT_EQ(moving.trajectory.wall_offset_mm.size(), 3 * moving.trajectory.samples());
}
