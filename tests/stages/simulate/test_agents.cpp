// The multi-agent protocol, link by link: which joints an agent commands, that its orders move
// the sensing link away from the wall while the head keeps its orientation, the threshold, the
// relaxation of a free agent, and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "stages/simulate/agents.hpp"
#include "stages/simulate/dynamics.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

SimulationModel chain(int links) {
  ChainDesign d;
  d.links.lengths_mm.assign(static_cast<size_t>(links), 6.0);
  return model_from_design(d);  // alternate x/y, 4 links per agent, threshold 0.01 N
}

struct Pose {
  std::vector<Vec3> centre;  // world, per link
  Mat3 head;
};

Pose pose(const SimulationModel& m, const Eigen::VectorXd& q) {
  ChainData d(m.chain);
  forward_kinematics(m.chain, d, q, Eigen::VectorXd::Zero(q.size()));
  Pose p;
  p.centre.resize(static_cast<size_t>(m.chain.n_links + 1));
  for (int b = 1; b <= m.chain.n_links; ++b)
    p.centre[static_cast<size_t>(b)] = d.world_p[b] + d.world_R[b].col(2) * (0.5 * m.chain.length_m[b]);
  p.head = d.world_R[m.chain.n_links];
  return p;
}

}  // namespace

TEST(Agents, FourLinkAgentsCommandTheJointsBeforeAndAfterTheirLink) {
  const SimulationModel m = chain(10);
  const AgentsController a(m);
  // Joint j turns about x for odd j, y for even j. Agent 5 (joint 5 about x) spans links 4..7:
  // x before it is joint 5, after it 7; y before it 4, after it 6.
  EXPECT_EQ(a.preceding_joint(5, 0), 5);
  EXPECT_EQ(a.next_joint(5, 0), 7);
  EXPECT_EQ(a.preceding_joint(5, 1), 4);
  EXPECT_EQ(a.next_joint(5, 1), 6);
  // At the base, agent 1 has no y joint before it; at the head, agent 10 has none after it.
  EXPECT_EQ(a.preceding_joint(1, 1), 0);
  EXPECT_EQ(a.preceding_joint(1, 0), 1);
  EXPECT_EQ(a.next_joint(1, 0), 3);
  EXPECT_EQ(a.preceding_joint(10, 1), 10);
  EXPECT_EQ(a.next_joint(10, 1), 0);
  EXPECT_EQ(a.preceding_joint(10, 0), 9);
  EXPECT_EQ(a.next_joint(10, 0), 0);
}

TEST(Agents, OrdersMoveTheLinkAwayFromTheWallAndKeepTheHeadOrientation) {
  const SimulationModel m = chain(10);
  const int N = 10;
  for (int link : {3, 5, 6})
    for (const Vec3& wall : {Vec3(0.05, 0, 0), Vec3(0, -0.08, 0), Vec3(0.03, 0.04, 0.01)}) {
      AgentsController a(m);
      std::vector<Vec3> sensed(N + 1, Vec3::Zero());
      sensed[static_cast<size_t>(link)] = wall;  // from the link into the wall, link frame
      Eigen::VectorXd q = Eigen::VectorXd::Zero(N + 1), orders = Eigen::VectorXd::Zero(N + 1);
      std::vector<char> engaged(N + 1, 0);
      for (int k = 0; k < 20; ++k) a.update(sensed, q, 0.005, orders, engaged);
      const Pose before = pose(m, q);
      Eigen::VectorXd moved = q;
      for (int j = 1; j <= N; ++j) moved[j] = orders[j];
      const Pose after = pose(m, moved);
      // The straight chain's frames are the base frame: link and world directions coincide.
      const Vec3 shift = after.centre[static_cast<size_t>(link)] - before.centre[static_cast<size_t>(link)];
      EXPECT_LT(shift.dot(wall), -1e-3 * shift.norm() * wall.norm()) << "link " << link;
      // Lateral shift against the wall's direction in both axes it has.
      for (int axis = 0; axis < 2; ++axis)
        if (std::abs(wall[axis]) > 0.02) {
          EXPECT_LT(shift[axis] * wall[axis], 0.0) << link << " " << axis;
        }
      // Only the four joints of the agent move, and only they are driven; orders sum to zero per
      // axis type.
      for (int j = 1; j <= N; ++j) {
        const bool in_agent = j >= link - 1 && j <= link + 2;
        if (!in_agent) {
          EXPECT_EQ(orders[j], 0.0) << j;
        }
        if (orders[j] != 0.0) {
          EXPECT_TRUE(engaged[j]) << j;
        }
        EXPECT_EQ(bool(engaged[j]), in_agent && orders[j] != 0.0) << j;
      }
      EXPECT_NEAR(orders[link] + orders[link + 2], 0.0, 1e-15);
      EXPECT_NEAR(orders[link - 1] + orders[link + 1], 0.0, 1e-15);
      // The head keeps its orientation: each axis type turns by opposite angles a and -a, b and
      // -b, so R_y(b) R_x(a) R_y(-b) R_x(-a) is the identity up to the commutator's second order
      // term, a rotation by about |a b| (exactly zero when one axis type is idle).
      const double turn = Eigen::AngleAxisd(before.head.transpose() * after.head).angle();
      const double ox = std::abs(orders[link]), oy = std::abs(orders[link - 1]);
      EXPECT_LT(turn, 1.01 * ox * oy + 1e-14) << "link " << link << " turn " << turn;
      EXPECT_GT(std::max(ox, oy), 1e-3);  // while the agent's orders are not small
    }
}

TEST(Agents, ThresholdRelaxationAndDeterminism) {
  const SimulationModel m = chain(8);
  AgentsController a(m), b(m);
  std::vector<Vec3> sensed(9, Vec3::Zero());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(9), orders = Eigen::VectorXd::Zero(9), orders_b = orders;
  std::vector<char> engaged(9, 0), engaged_b(9, 0);
  // Below the threshold (10 mN) nothing happens.
  sensed[4] = Vec3(0.009, 0, 0);
  a.update(sensed, q, 0.005, orders, engaged);
  EXPECT_EQ(orders.cwiseAbs().maxCoeff(), 0.0);
  for (char e : engaged) EXPECT_FALSE(e);  // nothing sensed: every joint left to its springs
  // Above it, the order grows at gain / integration time per newton of excess.
  sensed[4] = Vec3(0.11, 0, 0);
  for (int k = 0; k < 10; ++k) {
    a.update(sensed, q, 0.005, orders, engaged);
    b.update(sensed, q, 0.005, orders_b, engaged_b);
  }
  EXPECT_EQ(orders, orders_b);
  // Link 4's joint turns about y: a force along +x is along the displacement that joint 4 gives
  // (y x z = x), and its order moves against it.
  const double expected = m.agents.gain_rad_per_N / m.agents.integration_time_s * 0.10 * 0.05;
  EXPECT_NEAR(a.amplitude(4, 1), -expected, 1e-12);
  EXPECT_NEAR(orders[4], -expected, 1e-12);
  // Free again: the orders relax with relax_time_s.
  sensed[4].setZero();
  for (int k = 0; k < 200; ++k) a.update(sensed, q, 0.005, orders, engaged);
  EXPECT_NEAR(a.amplitude(4, 1), -expected * std::exp(-1.0 / m.agents.relax_time_s), 1e-12);
  EXPECT_TRUE(engaged[4]);
  // Below release_rad the order is dropped and the joints are released.
  for (int k = 0; k < 2000 && a.amplitude(4, 1) != 0.0; ++k) a.update(sensed, q, 0.005, orders, engaged);
  EXPECT_EQ(a.amplitude(4, 1), 0.0);
  EXPECT_FALSE(engaged[4]);
  EXPECT_FALSE(engaged[6]);
}
