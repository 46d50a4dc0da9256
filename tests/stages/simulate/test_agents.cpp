// The multi-agent protocol, joint by joint: the wall's torque each agent computes from its
// neighbour's message against a direct sum over the chain's world frames, the yield and
// opposite orders and their directions, the threshold and the release, and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "stages/simulate/agents.hpp"
#include "stages/simulate/dynamics.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

SimulationModel chain(int links) {
  ChainDesign d;
  d.links.lengths_mm.assign(static_cast<size_t>(links), 6.0);
  return model_from_design(d);  // alternate x/y, 4 links per agent, threshold 1 mN
}

struct Frames {
  std::vector<Vec3> centre;  // world, per link
  std::vector<Vec3> origin;  // world, joint j at link j's origin
  std::vector<Mat3> R;
  Mat3 head;
};

Frames frames(const SimulationModel& m, const Eigen::VectorXd& q) {
  ChainData d(m.chain);
  forward_kinematics(m.chain, d, q, Eigen::VectorXd::Zero(q.size()));
  Frames f;
  const size_t n = static_cast<size_t>(m.chain.n_links + 1);
  f.centre.resize(n);
  f.origin.resize(n);
  f.R.resize(n);
  for (int b = 1; b <= m.chain.n_links; ++b) {
    const size_t B = static_cast<size_t>(b);
    f.R[B] = d.world_R[b];
    f.origin[B] = d.world_p[b];
    f.centre[B] = d.world_p[b] + d.world_R[b].col(2) * (0.5 * m.chain.length_m[b]);
  }
  f.head = d.world_R[m.chain.n_links];
  return f;
}

Eigen::VectorXd bent(int links, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(links + 1);
  q[0] = 0.01;
  for (int j = 1; j <= links; ++j) q[j] = u(rng);
  return q;
}

}  // namespace

TEST(Agents, AgentsSendTheOppositeOrderToTheNextJointOfTheirType) {
  const SimulationModel m = chain(10);
  const AgentsController a(m);
  // Agent j spans links j .. j + 3; the axes alternate, so its next joint of j's type is j + 2.
  for (int j = 1; j <= 8; ++j) EXPECT_EQ(a.next_joint(j), j + 2) << j;
  EXPECT_EQ(a.next_joint(9), 0);
  EXPECT_EQ(a.next_joint(10), 0);
  // Two-link agents in 3D hold one joint of each type: no opposite order (the paper's reason for
  // four-link agents).
  ChainDesign d;
  d.links.lengths_mm.assign(10, 6.0);
  d.controller.agents.links_per_agent = 2;
  const SimulationModel m2 = model_from_design(d);
  const AgentsController a2(m2);
  for (int j = 1; j <= 10; ++j) EXPECT_EQ(a2.next_joint(j), 0) << j;
  // k_j: the sheath's 0.5 N mm / rad and both martensitic springs, 2 a^2 G_M d^4 / (8 D^3 n).
  const double k_spring = 7.5e9 * std::pow(0.15e-3, 4) / (8.0 * std::pow(1e-3, 3) * 10.0);
  EXPECT_NEAR(a.stiffness_Nm_rad(3), 0.5e-3 + 2.0 * 1e-6 * k_spring, 1e-12);
}

TEST(Agents, WallTorquesFromNeighbourMessagesEqualTheDirectSumOverTheChain) {
  // The agents' chain of messages, each in its own link frame, against the torque about each
  // joint's world axis of every contact force beyond it, applied at the link centres (from FK).
  const int N = 12;
  const SimulationModel m = chain(N);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (unsigned trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = bent(N, 100 + trial);
    std::vector<Vec3> sensed(N + 1, Vec3::Zero());
    for (int i = 1; i <= N; ++i)
      if (i % 3 != 0) sensed[static_cast<size_t>(i)] = Vec3(u(rng), u(rng), u(rng));
    AgentsController a(m);
    Eigen::VectorXd orders = Eigen::VectorXd::Zero(N + 1);
    std::vector<char> engaged(N + 1, 0);
    a.update(sensed, q, 0.005, orders, engaged);
    const Frames f = frames(m, q);
    for (int j = 1; j <= N; ++j) {
      const size_t J = static_cast<size_t>(j);
      const Vec3 axis = f.R[J].col(m.chain.axis[j] == sim::JointAxis::X ? 0 : 1);
      double M = 0.0;
      for (int i = j; i <= N; ++i) {
        const size_t I = static_cast<size_t>(i);
        M += axis.dot((f.centre[I] - f.origin[J]).cross(-(f.R[I] * sensed[I])));
      }
      // Tolerance: rounding of a dozen 3x3 products on millimetre arms and 0.05 N forces.
      EXPECT_NEAR(a.wall_moment_Nm(j), M, 1e-15) << "trial " << trial << " joint " << j;
    }
  }
}

TEST(Agents, YieldOrdersMoveTheSensingLinkAwayFromTheWall) {
  const int N = 10;
  const SimulationModel m = chain(N);
  for (unsigned seed : {1u, 2u, 3u})
    for (int link : {3, 6, 10})
      for (const Vec3& wall : {Vec3(0.05, 0, 0), Vec3(0, -0.08, 0), Vec3(0.03, 0.04, 0.01)}) {
        const Eigen::VectorXd q = bent(N, seed);
        AgentsController a(m);
        std::vector<Vec3> sensed(N + 1, Vec3::Zero());
        sensed[static_cast<size_t>(link)] = wall;  // from the link into the wall, link frame
        Eigen::VectorXd orders = Eigen::VectorXd::Zero(N + 1);
        std::vector<char> engaged(N + 1, 0);
        a.update(sensed, q, 0.005, orders, engaged);
        // Driven: the joints at and before the link, and the opposite orders' joints.
        for (int j = 1; j <= N; ++j) {
          const bool yields = j <= link;
          const bool opposite = j >= 3 && j - 2 <= link;
          EXPECT_EQ(bool(engaged[j]), yields || opposite) << "link " << link << " joint " << j;
          if (!engaged[j]) {
            EXPECT_EQ(orders[j], 0.0);
          }
        }
        // Yield: each joint's offset has the sign of the wall's torque on it, of size
        // yield_gain M / k; the opposite orders take a quarter of it away two joints further.
        for (int j = 1; j <= N; ++j) {
          double expected = j <= link ? a.wall_moment_Nm(j) / a.stiffness_Nm_rad(j) : 0.0;
          if (j >= 3 && j - 2 <= link) expected -= 0.25 * a.wall_moment_Nm(j - 2) / a.stiffness_Nm_rad(j - 2);
          const double lim = m.joints[j].limit_rad;
          if (engaged[j]) {
            EXPECT_NEAR(orders[j], std::clamp(q[j] + expected, -lim, lim), 1e-12) << j;
          }
        }
        // A small step along the yield orders moves the sensing link's centre against the
        // sensed force (the interaction decreases), to first order.
        Eigen::VectorXd step = q;
        const double h = 1e-4;
        for (int j = 1; j <= link; ++j) step[j] += h * a.wall_moment_Nm(j) / a.stiffness_Nm_rad(j);
        const Frames before = frames(m, q), after = frames(m, step);
        const size_t L = static_cast<size_t>(link);
        const Vec3 F_world = before.R[L] * wall;
        EXPECT_LT((after.centre[L] - before.centre[L]).dot(F_world), 0.0) << "link " << link << " seed " << seed;
      }
}

TEST(Agents, OppositeOrdersKeepTheHeadOrientationOnAStraightChain) {
  // With the paper's whole opposite order (fraction 1), a contact on link 4 of a straight chain
  // tilts the links before it and the opposite orders turn the chain back beyond: the head keeps
  // its orientation exactly, the axes of one type being parallel on a straight chain. The force
  // (5 mN) keeps every order within the joints' stops.
  ChainDesign d;
  d.links.lengths_mm.assign(8, 6.0);
  d.controller.agents.opposite_order_fraction = 1.0;
  const SimulationModel m = model_from_design(d);
  const int N = 8;
  AgentsController a(m);
  std::vector<Vec3> sensed(N + 1, Vec3::Zero());
  sensed[4] = Vec3(0.005, 0, 0);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(N + 1), orders = q;
  std::vector<char> engaged(N + 1, 0);
  a.update(sensed, q, 0.005, orders, engaged);
  // A force along x on a straight chain has no torque about the x joints (1, 3): only the y
  // joints (2, 4) yield, and joints 4 and 6 receive their opposite orders.
  EXPECT_EQ(a.wall_moment_Nm(1), 0.0);
  EXPECT_EQ(a.wall_moment_Nm(3), 0.0);
  EXPECT_LT(a.wall_moment_Nm(2), 0.0);  // rotating y by + moves +z points to +x: the wall pushes -x
  EXPECT_LT(a.wall_moment_Nm(4), 0.0);
  Eigen::VectorXd moved = Eigen::VectorXd::Zero(N + 1);
  for (int j = 1; j <= N; ++j) moved[j] = orders[j];
  const double turn = Eigen::AngleAxisd(frames(m, q).head.transpose() * frames(m, moved).head).angle();
  for (int j = 1; j <= N; ++j) EXPECT_LT(std::abs(orders[j]), m.joints[j].limit_rad) << j;
  EXPECT_NEAR(turn, 0.0, 1e-12);
  // The tilt itself is real: link 4 moved away from the wall (-x).
  EXPECT_LT(frames(m, moved).centre[4].x(), -1e-4);
}

TEST(Agents, ThresholdReleaseAndDeterminism) {
  const SimulationModel m = chain(8);
  AgentsController a(m), b(m);
  std::vector<Vec3> sensed(9, Vec3::Zero());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(9), orders = Eigen::VectorXd::Zero(9), orders_b = orders;
  std::vector<char> engaged(9, 0), engaged_b(9, 0);
  // Below the threshold (1 mN) nothing is driven.
  sensed[4] = Vec3(0.0009, 0, 0);
  a.update(sensed, q, 0.005, orders, engaged);
  EXPECT_EQ(orders.cwiseAbs().maxCoeff(), 0.0);
  for (char e : engaged) EXPECT_FALSE(e);
  // Above it, joints 1..4 yield and 3..6 carry opposite orders; 7 and 8 stay free.
  sensed[4] = Vec3(0.11, 0, 0);
  for (int k = 0; k < 10; ++k) {
    a.update(sensed, q, 0.005, orders, engaged);
    b.update(sensed, q, 0.005, orders_b, engaged_b);
  }
  EXPECT_EQ(orders, orders_b);
  EXPECT_EQ(engaged, engaged_b);
  for (int j = 1; j <= 6; ++j) EXPECT_TRUE(engaged[j]) << j;
  EXPECT_FALSE(engaged[7]);
  EXPECT_FALSE(engaged[8]);
  // Free again: the joints stay driven for relax_time_s, holding their angles, then go back to
  // their springs.
  sensed[4].setZero();
  const int hold_periods = static_cast<int>(std::lround(m.agents.relax_time_s / 0.005));
  for (int k = 0; k < hold_periods - 1; ++k) a.update(sensed, q, 0.005, orders, engaged);
  EXPECT_TRUE(engaged[4]);
  EXPECT_EQ(orders[4], q[4]);
  for (int k = 0; k < 2; ++k) a.update(sensed, q, 0.005, orders, engaged);
  for (char e : engaged) EXPECT_FALSE(e);
  EXPECT_EQ(orders.cwiseAbs().maxCoeff(), 0.0);
}
