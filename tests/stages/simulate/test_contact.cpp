// Penalty contact against a planar wall whose signed distance is exact on the grid.
#include <gtest/gtest.h>

#include <cmath>

#include "stages/simulate/contact.hpp"
#include "stages/simulate/dynamics.hpp"
#include "tests/support/plane_grid.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

// phi(x) = x - wall_mm: the lumen is x < wall, the tissue beyond.
DistanceGrid plane_grid(double wall_mm) {
  return endoproto::testing::plane_grid(Eigen::Vector3d::UnitX(), wall_mm, {41, 41, 61}, {0.5, 0.5, 0.5}, {-10, -10, -5});
}

}  // namespace

TEST(Contact, InteractionPointsLieOnTheLinkSurface) {
  const ChainModel m = make_cylinder_chain({0.01, 0.008}, 0.0015, 0.0, 7900, 0.001);
  const auto pts = make_interaction_points(m, 3, 8);
  EXPECT_EQ(pts.size(), 2u * 3u * 8u + 8u + 1u);
  for (const auto& p : pts) {
    if (p.local_m.head<2>().norm() > 0) {
      EXPECT_NEAR(p.local_m.head<2>().norm(), 0.0015, 1e-15);
    }
    EXPECT_GE(p.local_m.z(), 0.0);
    EXPECT_LE(p.local_m.z(), m.length_m[p.body] + 1e-15);
  }
}

TEST(Contact, KelvinVoigtForceIsStiffnessTimesDepthAlongTheNormal) {
  // One link along world z at x = 0, radius 1.5 mm; the wall at x = 1.2 mm: the points on the
  // +x side penetrate by 0.3 mm * cos(angle) where positive.
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  ChainData d(m);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(2), qd = Eigen::VectorXd::Zero(2);
  forward_kinematics(m, d, q, qd);
  const DistanceGrid grid = plane_grid(1.2);
  ContactParams params;
  params.friction_coefficient = 0.0;
  params.interpolation = GridInterpolation::Trilinear;
  const auto pts = make_interaction_points(m, 1, 4);  // angles 0, 90, 180, 270 deg + tip ring
  ContactSummary s;
  accumulate_contact_forces(m, d, grid, pts, params, s);
  // Penetrating: the ring point at angle 0 (z = 5 mm) and the tip rim point at angle 0.
  EXPECT_EQ(s.active_points, 2);
  EXPECT_NEAR(s.max_penetration_m, 0.3e-3, 1e-9);
  // Tolerance: the grid stores float32, so depths carry a relative error of about 1e-7.
  EXPECT_NEAR(s.total_normal_force_N, 2 * params.stiffness_N_m * 0.3e-3, 1e-7);
  // The force pushes along -x; its moment about the body origin is r x F.
  const Vec6& f = d.f_ext[1];
  EXPECT_NEAR(f[3], -2 * params.stiffness_N_m * 0.3e-3, 1e-7);
  EXPECT_NEAR(f[4], 0.0, 1e-12);
  const double Fx = f[3];
  EXPECT_NEAR(f[1], (0.005 + 0.010) * Fx / 2, 1e-12);  // M_y = z F_x, half of Fx at each point
}

TEST(Contact, DampingActsOnPenetrationVelocityAndNeverPulls) {
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  ChainData d(m);
  const DistanceGrid grid = plane_grid(1.4);
  ContactParams params;
  params.friction_coefficient = 0.0;
  const auto pts = make_interaction_points(m, 1, 4);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2), qd = Eigen::VectorXd::Zero(2);
  // Rotating about x does not move points along x; rotate about y instead through the base.
  m.base_rotation = Eigen::AngleAxisd(0.0, Vec3::UnitZ()).toRotationMatrix();
  ContactSummary rest, moving_in, moving_out;
  forward_kinematics(m, d, q, qd);
  accumulate_contact_forces(m, d, grid, pts, params, rest);
  // Carriage velocity is along base z, tangential to the wall: friction-free, no change.
  qd[0] = 0.01;
  forward_kinematics(m, d, q, qd);
  accumulate_contact_forces(m, d, grid, pts, params, moving_in);
  EXPECT_NEAR(moving_in.total_normal_force_N, rest.total_normal_force_N, 1e-12);
  // Tilt the base so insertion moves the link into the wall (+x) or away from it.
  m.base_rotation = Eigen::AngleAxisd(0.2, Vec3::UnitY()).toRotationMatrix();
  forward_kinematics(m, d, q, qd);
  for (auto& f : d.f_ext) f.setZero();
  accumulate_contact_forces(m, d, grid, pts, params, moving_in);
  qd[0] = -0.01;
  forward_kinematics(m, d, q, qd);
  for (auto& f : d.f_ext) f.setZero();
  accumulate_contact_forces(m, d, grid, pts, params, moving_out);
  qd[0] = 0.0;
  forward_kinematics(m, d, q, qd);
  for (auto& f : d.f_ext) f.setZero();
  accumulate_contact_forces(m, d, grid, pts, params, rest);
  EXPECT_GT(moving_in.total_normal_force_N, rest.total_normal_force_N);
  EXPECT_LT(moving_out.total_normal_force_N, rest.total_normal_force_N);
  // Withdrawing fast (20 m/s: c delta_dot = 2 N outweighs k delta for the 2.3 mm deep tip):
  // damping would exceed the spring, but the wall does not pull.
  qd[0] = -20.0;
  forward_kinematics(m, d, q, qd);
  for (auto& f : d.f_ext) f.setZero();
  ContactSummary fast_out;
  accumulate_contact_forces(m, d, grid, pts, params, fast_out);
  EXPECT_EQ(fast_out.active_points, 0);
  for (const auto& f : d.f_ext) EXPECT_EQ(f.norm(), 0.0);
}

TEST(Contact, FrictionOpposesSlidingAndIsBoundedByMuTimesNormal) {
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  ChainData d(m);
  const DistanceGrid grid = plane_grid(1.2);
  ContactParams params;
  params.friction_coefficient = 0.3;
  const auto pts = make_interaction_points(m, 1, 4);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2), qd = Eigen::VectorXd::Zero(2);
  qd[0] = 0.05;  // sliding along +z, tangent to the wall
  forward_kinematics(m, d, q, qd);
  ContactSummary s;
  accumulate_contact_forces(m, d, grid, pts, params, s);
  const double Fz = d.f_ext[1][5];
  EXPECT_LT(Fz, 0.0);
  EXPECT_NEAR(-Fz, 0.3 * s.total_normal_force_N * 0.05 / std::sqrt(0.05 * 0.05 + 1e-6), 1e-12);
}

namespace {

// Generalised force J^T f_ext of the contact at (q, qd), with gravity off: RNEA at rest returns
// -J^T f_ext for the f_ext left by the contact.
Eigen::VectorXd contact_generalised_force(const ChainModel& m, const DistanceGrid& grid,
                                          const std::vector<InteractionPoint>& pts, const ContactParams& params,
                                          const Eigen::VectorXd& q, const Eigen::VectorXd& qd, ChainData& d) {
  for (auto& f : d.f_ext) f.setZero();
  forward_kinematics(m, d, q, qd);
  ContactSummary s;
  accumulate_contact_forces(m, d, grid, pts, params, s);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.dofs());
  rnea(m, d, q, zero, zero);
  return -d.tau;
}

}  // namespace

TEST(Contact, LinearisationMatchesFiniteDifferences) {
  // The implicit integrator's K_ext and D_ext against central differences of the generalised
  // contact force, on a 3-link chain leaning into the oblique plane wall: D (damping; friction at
  // a fixed normal force) by differences in qd at fixed q, K by differences in the insertion s
  // (which moves every body without turning the Jacobian). The normal of a plane is constant, so
  // the only terms the linearisation leaves out are absent here: damping off while friction is
  // checked, the chain at rest while K is. Tolerance 1e-4 relative to the matrix: the grid stores
  // float32 distances of up to 10 mm at 0.5 mm nodes, so the interpolated slope the differences
  // see differs from the unit normal the linearisation uses by a few 1e-6.
  ChainModel m = make_cylinder_chain({0.01, 0.008, 0.008}, 0.0015, 0.0, 7900, 0.001);
  m.base_rotation = Eigen::AngleAxisd(0.3, Vec3(0.2, 1, 0.4).normalized()).toRotationMatrix();
  m.base_position_m = Vec3(-0.001, 0.0, -0.004);
  const DistanceGrid grid = plane_grid(1.2);
  const auto pts = make_interaction_points(m, 3, 8);
  ChainData d(m);
  Eigen::VectorXd q(4), qd(4);
  q << 0.001, 0.15, -0.2, 0.25;
  qd << 0.004, 0.3, -0.2, 0.5;
  const int nb = m.dofs();
  Eigen::MatrixXd J_D(nb, nb), J_K(nb, nb);

  for (int pass = 0; pass < 2; ++pass) {
    ContactParams params;
    params.interpolation = GridInterpolation::Trilinear;
    params.broad_phase = false;
    if (pass == 0) params.damping_Ns_m = 0.0;         // friction alone in D
    else params.friction_coefficient = 0.0;           // damping alone in D
    // The joint-space matrix J^T A J of the linearisation at (q, v), A = D_ext or K_ext.
    auto linearised = [&](const Eigen::VectorXd& v, bool stiffness, Eigen::MatrixXd& out) {
      for (auto& k : d.K_ext) k.setZero();
      for (auto& k : d.D_ext) k.setZero();
      d.linearise_ext = true;
      contact_generalised_force(m, grid, pts, params, q, v, d);
      d.linearise_ext = false;
      const std::vector<Mat6> A = stiffness ? d.K_ext : d.D_ext;
      joint_space_matrix(m, d, A, out);
    };
    linearised(qd, false, J_D);
    const double hv = 1e-6;
    Eigen::MatrixXd fd(nb, nb);
    for (int i = 0; i < nb; ++i) {
      Eigen::VectorXd a = qd, b = qd;
      a[i] += hv;
      b[i] -= hv;
      fd.col(i) = -(contact_generalised_force(m, grid, pts, params, q, a, d) -
                    contact_generalised_force(m, grid, pts, params, q, b, d)) / (2 * hv);
    }
    ASSERT_GT(J_D.norm(), 0.0);
    EXPECT_LE((fd - J_D).norm(), 1e-4 * J_D.norm()) << "pass " << pass << "\n" << fd << "\n\n" << J_D;

    // K at rest, column of the insertion.
    const Eigen::VectorXd rest = Eigen::VectorXd::Zero(nb);
    linearised(rest, true, J_K);
    const double hs = 1e-9;
    Eigen::VectorXd a = q, b = q;
    a[0] += hs;
    b[0] -= hs;
    const Eigen::VectorXd col = -(contact_generalised_force(m, grid, pts, params, a, rest, d) -
                                  contact_generalised_force(m, grid, pts, params, b, rest, d)) / (2 * hs);
    ASSERT_GT(J_K.col(0).norm(), 0.0);
    EXPECT_LE((col - J_K.col(0)).norm(), 1e-4 * J_K.col(0).norm()) << col.transpose() << "\n" << J_K.col(0).transpose();
  }
}

TEST(Contact, IntroducerBoreHoldsThePointsBehindTheEntryPlane) {
  // One link along world z from the origin, radius 1.5 mm, wholly behind the entry plane at
  // z = 20 mm; the bore (radius 1.75 mm) is centred on the z axis. The grid's wall (x = 9 mm) is
  // out of reach, so every force comes from the bore: with the link's axis offset by 0.5 mm
  // along x, a surface point at angle a lies at |(0.5 + 1.5 cos a, 1.5 sin a)| mm from the axis
  // and is pushed back radially by k times its excess over 1.75 mm.
  ChainModel m = make_cylinder_chain({0.01}, 0.0015, 0.0, 7900, 0.001);
  const DistanceGrid grid = plane_grid(9.0);
  ContactParams params;
  params.friction_coefficient = 0.0;
  params.damping_Ns_m = 0.0;
  params.interpolation = GridInterpolation::Trilinear;
  params.entry_point_m = Vec3(0, 0, 0.02);
  params.entry_direction = Vec3::UnitZ();
  params.introducer_radius_m = 0.00175;
  const auto pts = make_interaction_points(m, 3, 8);
  // The contact of the chain at rest with q = 0, as it stands.
  struct Contact {
    ChainData d;
    ContactSummary s;
  };
  auto contact = [&] {
    Contact c{ChainData(m), {}};
    forward_kinematics(m, c.d, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(2));
    accumulate_contact_forces(m, c.d, grid, pts, params, c.s);
    return c;
  };

  // Centred: nothing touches, and the broad phase proves it without a grid sample.
  {
    const Contact c = contact();
    EXPECT_EQ(c.s.introducer_normal_force_N, 0.0);
    EXPECT_EQ(c.s.grid_samples, 0);
    EXPECT_EQ(c.d.f_ext[1].norm(), 0.0);
  }

  m.base_position_m = Vec3(0.0005, 0, 0);
  double expected_N = 0.0, expected_fx = 0.0, deepest = 0.0;
  for (const InteractionPoint& p : pts) {
    const Eigen::Vector2d r = Eigen::Vector2d(0.0005, 0) + p.local_m.head<2>();
    const double excess = r.norm() - 0.00175;
    if (excess <= 0) continue;
    expected_N += params.stiffness_N_m * excess;
    expected_fx -= params.stiffness_N_m * excess * r.x() / r.norm();
    deepest = std::max(deepest, excess);
  }
  ASSERT_GT(expected_N, 0.0);
  for (bool broad : {true, false}) {
    params.broad_phase = broad;
    const Contact c = contact();
    const ContactSummary& s = c.s;
    const ChainData& d = c.d;
    // The wall's figures (what the patient feels, what the sensors read) stay at zero.
    EXPECT_EQ(s.total_normal_force_N, 0.0);
    EXPECT_EQ(s.active_points, 0);
    EXPECT_EQ(s.max_penetration_m, 0.0);
    EXPECT_EQ(s.grid_samples, 0) << "broad phase " << broad;
    EXPECT_NEAR(s.introducer_normal_force_N, expected_N, 1e-12);
    EXPECT_NEAR(s.introducer_max_penetration_m, deepest, 1e-15);
    EXPECT_EQ(s.introducer_max_penetration_body, 1);
    EXPECT_NEAR(d.f_ext[1][3], expected_fx, 1e-12);  // back towards the axis
    EXPECT_NEAR(d.f_ext[1][4], 0.0, 1e-12);
    EXPECT_NEAR(d.f_ext[1][5], 0.0, 1e-15);
  }

  // Half past the entry plane (z 15..25 mm): the rings beyond it sample the grid instead.
  m.base_position_m = Vec3(0.0005, 0, 0.015);
  params.broad_phase = false;
  const ContactSummary s = contact().s;
  EXPECT_GT(s.grid_samples, 0);
  EXPECT_GT(s.introducer_normal_force_N, 0.0);
  EXPECT_LT(s.introducer_normal_force_N, expected_N);
}
