// The chain's rigid-body dynamics checked against independent routes and analytic mechanics.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>

#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/integrators.hpp"

using namespace endoproto::sim;

namespace {

// 10 mm steel-like links of 1 mm radius (about 0.25 g each), as MODELS.md sketches.
ChainModel test_chain(int n, double radius = 1e-3) {
  std::vector<double> lengths;
  for (int i = 0; i < n; ++i) lengths.push_back(0.008 + 0.001 * (i % 5));
  ChainModel m = make_cylinder_chain(lengths, radius, 0.0, 7900.0, 0.002);
  m.gravity_world = Vec3(0.3, -9.81, 1.2);
  m.base_rotation = Eigen::AngleAxisd(0.7, Vec3(1, 2, 0.5).normalized()).toRotationMatrix();
  m.base_position_m = Vec3(0.01, -0.02, 0.03);
  return m;
}

Eigen::VectorXd random_vector(std::mt19937& rng, int n, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

void random_external_forces(std::mt19937& rng, ChainData& d) {
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  for (auto& f : d.f_ext)
    for (int k = 0; k < 6; ++k) f[k] = u(rng);
}

}  // namespace

TEST(ChainModel, CylinderMassAndInertiaAreAnalytic) {
  double m;
  Vec3 c;
  Mat3 I;
  cylinder_body(0.01, 0.001, 0.0, 7900.0, m, c, I);
  const double m_expected = 7900.0 * std::numbers::pi * 1e-6 * 0.01;  // 0.248 g
  EXPECT_NEAR(m, m_expected, 1e-15);
  EXPECT_NEAR(c.z(), 0.005, 1e-15);
  EXPECT_NEAR(I(2, 2), m_expected * 1e-6 / 2.0, 1e-20);
  EXPECT_NEAR(I(0, 0), m_expected * (3e-6 + 1e-4) / 12.0, 1e-20);
  // Hollow: the mass of the removed core is gone, Izz = m (r^2 + ri^2) / 2.
  cylinder_body(0.01, 0.001, 0.0005, 7900.0, m, c, I);
  EXPECT_NEAR(m, m_expected * 0.75, 1e-15);
  EXPECT_NEAR(I(2, 2), m * (1e-6 + 0.25e-6) / 2.0, 1e-20);
}

TEST(Dynamics, AbaAgreesWithMassMatrixRoute) {
  std::mt19937 rng(3);
  for (int n : {1, 2, 5, 31}) {
    const ChainModel model = test_chain(n);
    ChainData d(model);
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::VectorXd q = random_vector(rng, model.dofs(), 1.0);
      const Eigen::VectorXd qd = random_vector(rng, model.dofs(), 2.0);
      const Eigen::VectorXd tau = random_vector(rng, model.dofs(), 1e-3);
      random_external_forces(rng, d);
      rnea(model, d, q, qd, Eigen::VectorXd::Zero(model.dofs()));
      const Eigen::VectorXd bias = d.tau;
      crba(model, d);
      const Eigen::MatrixXd M = d.M;
      const Eigen::VectorXd qdd_ref = M.ldlt().solve(tau - bias);
      aba(model, d, q, qd, tau);
      // Relative to the acceleration's scale; the mass matrix's condition number for 31 light
      // links reaches about 1e6, so 1e-10 relative is near double rounding times that.
      EXPECT_LT((d.qdd - qdd_ref).norm() / qdd_ref.norm(), 1e-10) << "n = " << n;
      EXPECT_LT((M - M.transpose()).norm(), 1e-18);
      EXPECT_GT(M.ldlt().vectorD().minCoeff(), 0.0);
    }
  }
}

TEST(Dynamics, InverseDynamicsInvertsForwardDynamics) {
  std::mt19937 rng(5);
  const ChainModel model = test_chain(12);
  ChainData d(model);
  const Eigen::VectorXd q = random_vector(rng, model.dofs(), 1.0);
  const Eigen::VectorXd qd = random_vector(rng, model.dofs(), 2.0);
  const Eigen::VectorXd tau = random_vector(rng, model.dofs(), 1e-3);
  random_external_forces(rng, d);
  aba(model, d, q, qd, tau);
  const Eigen::VectorXd qdd = d.qdd;
  rnea(model, d, q, qd, qdd);
  EXPECT_LT((d.tau - tau).norm() / tau.norm(), 1e-10);
}

TEST(Dynamics, PrescribedInsertionReturnsTheDriveForce) {
  std::mt19937 rng(9);
  const ChainModel model = test_chain(7);
  ChainData d(model);
  const Eigen::VectorXd q = random_vector(rng, model.dofs(), 1.0);
  const Eigen::VectorXd qd = random_vector(rng, model.dofs(), 2.0);
  Eigen::VectorXd tau = random_vector(rng, model.dofs(), 1e-3);
  aba(model, d, q, qd, tau, /*prescribed_insertion=*/true, 0.37);
  EXPECT_DOUBLE_EQ(d.qdd[0], 0.37);
  const Eigen::VectorXd qdd = d.qdd;
  const double drive = d.tau[0];
  // Free dynamics with that drive force must give back the same accelerations.
  tau[0] = drive;
  aba(model, d, q, qd, tau);
  EXPECT_LT((d.qdd - qdd).norm() / qdd.norm(), 1e-10);
}

TEST(Dynamics, KineticEnergyEqualsHalfQdMQd) {
  std::mt19937 rng(11);
  const ChainModel model = test_chain(9);
  ChainData d(model);
  const Eigen::VectorXd q = random_vector(rng, model.dofs(), 1.0);
  const Eigen::VectorXd qd = random_vector(rng, model.dofs(), 2.0);
  forward_kinematics(model, d, q, qd);
  crba(model, d);
  EXPECT_NEAR(kinetic_energy(model, d), 0.5 * qd.dot(d.M * qd), 1e-14);
}

// One hanging link: a compound pendulum, T = 2 pi sqrt(I_pivot / (m g L/2)).
TEST(Dynamics, SmallAnglePendulumPeriod) {
  ChainModel model = make_cylinder_chain({0.01}, 0.001, 0.0, 7900.0, 0.002);
  model.gravity_world = Vec3(0, 0, 9.81);  // base z points down
  const double m = model.mass_kg[1], L = 0.01;
  const double I_pivot = model.inertia_com[1](0, 0) + m * 0.25 * L * L;
  const double period = 2.0 * std::numbers::pi * std::sqrt(I_pivot / (m * 9.81 * 0.5 * L));
  ChainData d(model);
  const int n = model.dofs();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * n);
  y[1] = 1e-3;  // rad: the finite-amplitude correction theta0^2/16 is 6e-8
  const Eigen::VectorXd tau = Eigen::VectorXd::Zero(n);
  auto deriv = [&](double, const Eigen::VectorXd& s, Eigen::VectorXd& ds) {
    aba(model, d, s.head(n), s.tail(n), tau, true, 0.0);
    ds.head(n) = s.tail(n);
    ds.tail(n) = d.qdd;
  };
  RungeKuttaWorkspace w(2 * n);
  const double dt = period / 2000.0;
  double t = 0, previous = y[1];
  std::vector<double> crossings;  // downward zero crossings, linearly interpolated
  while (crossings.size() < 6) {
    rk4_step(deriv, t, dt, y, w);
    t += dt;
    if (previous > 0 && y[1] <= 0) crossings.push_back(t - dt * y[1] / (y[1] - previous));
    previous = y[1];
  }
  const double measured = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  EXPECT_NEAR(measured / period, 1.0, 1e-3);
  EXPECT_NEAR(measured / period, 1.0, 1e-5);  // what RK4 at 2000 steps per period really gives
}

// Five links, no damping, no contact, carriage held: total energy is conserved by the exact
// dynamics, so RK4's drift over 10 s measures the solver.
TEST(Dynamics, FiveLinkChainConservesEnergy) {
  ChainModel model = make_cylinder_chain({0.01, 0.01, 0.01, 0.01, 0.01}, 0.001, 0.0, 7900.0, 0.002);
  model.gravity_world = Vec3(0, -9.81, 0);  // across the chain: it swings in 3D
  ChainData d(model);
  const int n = model.dofs();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(2 * n);
  for (int i = 1; i < n; ++i) y[i] = 0.3 * ((i % 2) ? 1 : -1);
  const Eigen::VectorXd tau = Eigen::VectorXd::Zero(n);
  auto deriv = [&](double, const Eigen::VectorXd& s, Eigen::VectorXd& ds) {
    aba(model, d, s.head(n), s.tail(n), tau, true, 0.0);
    ds.head(n) = s.tail(n);
    ds.tail(n) = d.qdd;
  };
  auto energy = [&](const Eigen::VectorXd& s) {
    forward_kinematics(model, d, s.head(n), s.tail(n));
    return kinetic_energy(model, d) + potential_energy(model, d);
  };
  // Energy scale: the swing's potential energy range (about m g L per link).
  double scale = 0;
  for (int b = 1; b < n; ++b) scale += model.mass_kg[b] * 9.81 * 0.01;
  const double e0 = energy(y);
  RungeKuttaWorkspace w(2 * n);
  const double dt = 1e-4;
  double worst = 0;
  for (int step = 0; step < 100000; ++step) {
    rk4_step(deriv, step * dt, dt, y, w);
    if (step % 1000 == 0) worst = std::max(worst, std::abs(energy(y) - e0));
  }
  worst = std::max(worst, std::abs(energy(y) - e0));
  EXPECT_LT(worst / scale, 1e-6) << "relative drift " << worst / scale;
}

TEST(Dynamics, JointSpaceSolveAgreesWithTheDenseRoute) {
  // The O(N) solve of the implicit step, (sum_b J_b^T B_b J_b + diag(a)) x = r, against the dense
  // matrix of the same body matrices (CRBA's recursion) and an LDLT solve. B_b = a body's
  // inertia plus random positive semi-definite stiffness-like terms of comparable size, so the
  // off-inertia part is exercised. Tolerance 1e-10 relative (round-off of two O(N) recursions
  // against an O(N^3) factorisation on a 16-link chain).
  std::mt19937 rng(11);
  const ChainModel model = test_chain(15);
  ChainData d(model);
  const int nb = model.dofs();
  const Eigen::VectorXd q = random_vector(rng, nb, 1.0), qd = Eigen::VectorXd::Zero(nb);
  forward_kinematics(model, d, q, qd);
  std::vector<Mat6> B(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    Eigen::Matrix<double, 6, 3> G;
    for (int k = 0; k < 18; ++k) G(k % 6, k / 6) = random_vector(rng, 1, 1.0)[0];
    B[b] = model.spatial_inertia[b] + 1e-4 * G * G.transpose();
  }
  std::vector<double> arm(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) arm[b] = 1e-7 * (1 + b % 3);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nb, nb);
  joint_space_matrix(model, d, B, H);
  for (int b = 0; b < nb; ++b) H(b, b) += arm[b];
  const Eigen::VectorXd r = random_vector(rng, nb, 1e-3);
  Eigen::VectorXd x(nb);
  EXPECT_EQ(solve_joint_space(model, d, B, arm.data(), r, false, 0.0, x), 0.0);
  const Eigen::VectorXd dense = H.ldlt().solve(r);
  EXPECT_LE((x - dense).norm(), 1e-10 * dense.norm());

  // Joint 0 imposed: the other rows hold, and the reaction closes row 0.
  const double x0 = 0.37 * dense[0];
  const double reaction = solve_joint_space(model, d, B, arm.data(), r, true, x0, x);
  EXPECT_EQ(x[0], x0);
  const Eigen::VectorXd residual = H * x - r;
  EXPECT_LE(residual.tail(nb - 1).norm(), 1e-10 * r.norm());
  EXPECT_NEAR(reaction, residual[0], 1e-10 * std::abs(residual[0]) + 1e-16);
  // With the spatial inertias, the matrix is the mass matrix itself.
  crba(model, d);
  joint_space_matrix(model, d, model.spatial_inertia, H);
  EXPECT_LE((H - d.M).norm(), 1e-14 * d.M.norm());
}

TEST(Dynamics, BodyForcesFoldedIntoTheSolveEqualRneaBias) {
  // The implicit step's right-hand side: h (tau - bias) with the bias of RNEA at qdd = 0, once
  // formed by rnea's own backward pass, now by the solve's (bias_forces' data.f, scaled by h).
  // Truth: the dense route, H x = r - h rnea(q, qd, 0), with H from CRBA's recursion on the same
  // body matrices; external forces and gravity included. Tolerance 1e-10 relative (two O(N)
  // recursions against an O(N^3) factorisation). bias_forces' energy equals kinetic_energy.
  std::mt19937 rng(12);
  ChainModel model = test_chain(12);
  model.gravity_world = Vec3(0.0, -9.81, 0.0);
  ChainData d(model);
  const int nb = model.dofs();
  const Eigen::VectorXd q = random_vector(rng, nb, 1.0), qd = random_vector(rng, nb, 2.0);
  for (int b = 0; b < nb; ++b) d.f_ext[b] = random_vector(rng, 6, 1e-3);
  rnea(model, d, q, qd, Eigen::VectorXd::Zero(nb));
  const Eigen::VectorXd bias = d.tau;
  std::vector<Mat6> B(static_cast<size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    Eigen::Matrix<double, 6, 2> G;
    for (int k = 0; k < 12; ++k) G(k % 6, k / 6) = random_vector(rng, 1, 1.0)[0];
    B[b] = model.spatial_inertia[b] + 1e-4 * G * G.transpose();
  }
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nb, nb);
  joint_space_matrix(model, d, B, H);
  const double h = 5e-4;
  const Eigen::VectorXd r = random_vector(rng, nb, 1e-3);
  const Eigen::VectorXd dense = H.ldlt().solve(r - h * bias);

  forward_kinematics(model, d, q, qd);
  const double energy = bias_forces(model, d);
  EXPECT_NEAR(energy, kinetic_energy(model, d), 1e-14 * std::abs(energy));
  Eigen::VectorXd x(nb);
  EXPECT_EQ(solve_joint_space(model, d, B, nullptr, r, false, 0.0, x, &d.f, h), 0.0);
  EXPECT_LE((x - dense).norm(), 1e-10 * dense.norm());
  // Joint 0 imposed: the reaction closes row 0 of the same system.
  bias_forces(model, d);
  const double x0 = 0.5 * dense[0];
  const double reaction = solve_joint_space(model, d, B, nullptr, r, true, x0, x, &d.f, h);
  const Eigen::VectorXd residual = H * x - (r - h * bias);
  EXPECT_LE(residual.tail(nb - 1).norm(), 1e-10 * r.norm());
  EXPECT_NEAR(reaction, residual[0], 1e-10 * (std::abs(residual[0]) + r.norm()));
}

TEST(Spatial, InertiaToParentIsTheCongruenceByTheMotionTransform) {
  // The block formula against X^T I X with the 6x6 motion-transform matrix, for a random
  // transform and a random symmetric matrix (an inertia plus stiffness-like terms). 1e-12
  // relative: a few 3x3 products against two 6x6 ones.
  std::mt19937 rng(5);
  Transform X;
  X.E = Eigen::AngleAxisd(1.1, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  X.r = Vec3(0.004, -0.002, 0.009);
  Mat6 G;
  for (int k = 0; k < 36; ++k) G(k % 6, k / 6) = random_vector(rng, 1, 1.0)[0];
  const Mat6 I = G * G.transpose() + spatial_inertia(0.01, Vec3(0.001, 0.002, 0.003), Mat3::Identity() * 1e-6);
  const Mat6 M = X.motion_matrix();
  const Mat6 expected = M.transpose() * I * M;
  EXPECT_LE((X.inertia_to_parent(I) - expected).norm(), 1e-12 * expected.norm());
}

TEST(Spatial, PinTransformsAgreeWithTheGeneralForm) {
  // A pin's transform (rotation about the parent's x or y axis, offset along its z) against the
  // same E and r taken as a general transform: the matrix, inertia_to_parent and the vector
  // maps, over random angles and random symmetric matrices. 1e-13 relative: a few products in
  // another order.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    for (const bool about_x : {true, false}) {
      const double q = angle(rng), L = 0.002 + 0.001 * trial;
      const Transform pin = Transform::pin(about_x, std::cos(q), std::sin(q), L);
      const Vec3 axis = about_x ? Vec3::UnitX() : Vec3::UnitY();
      Transform general;
      general.E = Eigen::AngleAxisd(q, axis).toRotationMatrix().transpose();
      general.r = Vec3(0, 0, L);
      EXPECT_LE((pin.E - general.E).norm(), 1e-15);
      Mat6 G;
      for (int k = 0; k < 36; ++k) G(k % 6, k / 6) = random_vector(rng, 1, 1.0)[0];
      const Mat6 I = G * G.transpose() + spatial_inertia(0.01, Vec3(0.001, 0.002, 0.003), Mat3::Identity() * 1e-6);
      const Mat6 expected = general.inertia_to_parent(I);
      EXPECT_LE((pin.inertia_to_parent(I) - expected).norm(), 1e-13 * expected.norm()) << "trial " << trial;
      const Vec6 m = G.col(0), f = G.col(1);
      EXPECT_LE((pin.apply_motion(m) - general.apply_motion(m)).norm(), 1e-14 * m.norm());
      EXPECT_LE((pin.inverse_force(f) - general.inverse_force(f)).norm(), 1e-14 * f.norm());
      EXPECT_LE((pin.apply_force(f) - general.apply_force(f)).norm(), 1e-14 * f.norm());
      EXPECT_LE((pin.inverse_motion(m) - general.inverse_motion(m)).norm(), 1e-14 * m.norm());
      EXPECT_LE((pin.apply_motion(m) - pin.motion_matrix() * m).norm(), 1e-14 * m.norm());
    }
  }
}
