// Trajectory follow-up orders against analytic centrelines.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/follow.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

// A quarter circle of radius R (mm) in the y-z plane, leaving the origin along +z and bending
// towards -y: c(a) = (0, -R (1 - cos(a / R)), R sin(a / R)).
Centreline arc_centreline(double R) {
  Centreline c;
  CentrelineBranch b;
  for (int k = 0; k <= 200; ++k) {
    const double a = 0.5 * std::numbers::pi * R * k / 200.0;
    CentrelinePoint p;
    p.position_mm = Eigen::Vector3d(0, -R * (1 - std::cos(a / R)), R * std::sin(a / R));
    p.radius_mm = 5.0;
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  build_nodes(c);
  return c;
}

}  // namespace

TEST(Follow, PathPointsFollowTheArcAndItsExtensions) {
  const DuctPath path = farthest_path(arc_centreline(60.0));
  const double R = 60.0;
  // Chords of 0.47 mm on a 60 mm radius: the polyline is within R (1 - cos(dtheta / 2)) of the
  // circle, 5e-4 mm; arcs differ from the circle's by a relative 1e-5.
  const Eigen::Vector3d p = path.point(30.0);
  EXPECT_NEAR(p.y(), -R * (1 - std::cos(0.5)), 2e-3);
  EXPECT_NEAR(p.z(), R * std::sin(0.5), 2e-3);
  // Behind the source: along the entry tangent, one-sided at the first point (tilted by half a
  // chord angle, 0.0039 rad): within 10 mm * 0.0039 = 0.04 mm of the circle's tangent +z.
  EXPECT_NEAR((path.point(-10.0) - Eigen::Vector3d(0, 0, -10)).norm(), 0.0, 0.045);
}

TEST(Follow, FarthestPathLeavesTheSourceAlongTheEntryAxis) {
  // A source inside a straight tube: one branch leaves it along +z (20 mm), the other along -z
  // (40 mm). The farthest end is the -z one; a chain entering along +z (the first branch, as
  // duct_entry takes it) must follow the +z branch. Positions exact: the points are copied.
  Centreline c;
  for (const double dir : {1.0, -1.0}) {
    CentrelineBranch b;
    for (int k = 0; k <= (dir > 0 ? 40 : 80); ++k) {
      CentrelinePoint p;
      p.position_mm = Eigen::Vector3d(0, 0, dir * 0.5 * k);
      p.radius_mm = 3.0;
      b.points.push_back(p);
    }
    c.branches.push_back(b);
  }
  build_nodes(c);
  ASSERT_EQ(c.branches[1].start_node, c.source_node());
  EXPECT_EQ(farthest_path(c).points_mm.back(), Eigen::Vector3d(0, 0, -40));
  const Eigen::Vector3d axis = branch_start_axis(c.branches[static_cast<std::size_t>(source_branch_index(c))]);
  ASSERT_LE((axis - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const DuctPath along = farthest_path(c, &axis);
  EXPECT_EQ(along.points_mm.back(), Eigen::Vector3d(0, 0, 20));
  EXPECT_DOUBLE_EQ(along.arc_mm.back(), 20.0);
  const Eigen::Vector3d across = Eigen::Vector3d::UnitX();
  EXPECT_THROW(farthest_path(c, &across), std::invalid_argument);
}

TEST(Follow, PathToAPointEndsWhereTheCentrelineComesNearestToIt) {
  // A Y: a trunk along +z (0..20 mm), then two straight branches in the x-z plane, to
  // (10, 0, 30) and (-10, 0, 30). Truth: the projection of the target on the nearer branch.
  Centreline c;
  auto branch = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n) {
    CentrelineBranch br;
    for (int k = 0; k <= n; ++k) {
      CentrelinePoint p;
      p.position_mm = a + (b - a) * (static_cast<double>(k) / n);
      p.radius_mm = 3.0;
      br.points.push_back(p);
    }
    c.branches.push_back(br);
  };
  const Eigen::Vector3d fork(0, 0, 20), right(10, 0, 30), left(-10, 0, 30);
  branch(Eigen::Vector3d::Zero(), fork, 40);
  branch(fork, right, 20);
  branch(fork, left, 20);
  build_nodes(c);
  ASSERT_EQ(c.source_node(), c.branches[0].start_node);
  // Off the left branch by 1 mm, across it, at 60 % of its length.
  const Eigen::Vector3d along = (left - fork).normalized(), across(along.z(), 0, -along.x());
  const Eigen::Vector3d on = fork + 0.6 * (left - fork);
  double distance = -1.0;
  const DuctPath p = path_to_point(c, on + across, nullptr, &distance);
  EXPECT_NEAR(distance, 1.0, 1e-12);
  EXPECT_NEAR((p.points_mm.back() - on).norm(), 0.0, 1e-12);
  EXPECT_NEAR(p.arc_mm.back(), 20.0 + 0.6 * (left - fork).norm(), 1e-9);
  // It runs through the trunk and the left branch only.
  for (const Eigen::Vector3d& q : p.points_mm) EXPECT_LE(q.x(), 1e-12);
  EXPECT_EQ(p.points_mm[40], fork);
  // A target beyond the right branch's end ends the path on that end.
  const DuctPath r = path_to_point(c, right + Eigen::Vector3d(5, 0, 5));
  EXPECT_EQ(r.points_mm.back(), right);
  // Only paths that leave along the entry axis count.
  const Eigen::Vector3d backwards = -Eigen::Vector3d::UnitZ();
  EXPECT_THROW(path_to_point(c, on, &backwards), std::invalid_argument);
}

TEST(Follow, OrdersPlaceTheKinematicChainOnTheArc) {
  // Six 10 mm links, fully inserted (the head's tip at arc 60 mm), on the 60 mm arc in the y-z
  // plane: a bend about x, so only the x joints (odd) bend and the y joints stay straight.
  ChainDesign d;
  d.links.lengths_mm.assign(6, 10.0);
  SimulationModel m = model_from_design(d);
  m.chain.base_position_m = Vec3(0, 0, -0.060);  // head at the source when s = 0
  const DuctPath path = farthest_path(arc_centreline(60.0));
  Eigen::VectorXd orders = Eigen::VectorXd::Zero(7);
  follow_orders(m, path, 0.060, orders);
  for (int j = 2; j <= 6; j += 2) EXPECT_NEAR(orders[j], 0.0, 1e-12) << j;
  ChainData data(m.chain);
  Eigen::VectorXd q = orders, qd = Eigen::VectorXd::Zero(7);
  q[0] = 0.060;
  forward_kinematics(m.chain, data, q, qd);
  // Truth: the arc. Each x joint turns two collinear links along a 20 mm chord: their shared
  // middle joint sits inside the circle by the chord's sagitta, R - sqrt(R^2 - 10^2) = 0.84 mm.
  const double R = 60.0, sagitta = R - std::sqrt(R * R - 100.0);
  const Eigen::Vector3d centre(0, -R, 0);
  for (int b = 1; b <= 6; ++b) {
    const Eigen::Vector3d tip = (data.world_p[b] + data.world_R[b] * Vec3(0, 0, 0.010)) * 1e3;
    EXPECT_NEAR((tip - centre).norm(), R, sagitta + 0.05) << "link " << b;
    // The pairs' ends (links 2, 4, 6) lie on the arc: 0.05 mm covers the polyline's chords.
    if (b % 2 == 0) {
      EXPECT_NEAR((tip - centre).norm(), R, 0.05) << "link " << b;
    }
    EXPECT_NEAR(tip.x(), 0.0, 1e-9);
  }
  // The head's tip reaches its place on the path (arc 60 mm) within the same bound.
  const Eigen::Vector3d head = (data.world_p[6] + data.world_R[6] * Vec3(0, 0, 0.010)) * 1e3;
  EXPECT_LT((head - path.point(60.0)).norm(), sagitta + 0.05);
}

TEST(Follow, PathStartIsDrawnOntoTheEntryLine) {
  // A path whose source lies 1 mm off a duct along +z (the hook of a given source), blended
  // over 13.4 mm onto the line from the source along +z. Truths: the source stays; beyond the
  // span nothing moves; within it every point moves onto the segment between its old place and
  // the line's point at its arc, by the cosine weight (1e-12 mm); the first segment then runs
  // along the line (the weight's slope is zero at the start: within 1 degree).
  DuctPath p;
  p.points_mm.push_back(Eigen::Vector3d(1.0, 0.0, 0.0));
  for (int k = 1; k <= 60; ++k) p.points_mm.push_back(Eigen::Vector3d(0.0, 0.0, 0.5 * k));
  p.arc_mm.push_back(0.0);
  for (std::size_t i = 1; i < p.points_mm.size(); ++i)
    p.arc_mm.push_back(p.arc_mm.back() + (p.points_mm[i] - p.points_mm[i - 1]).norm());
  const DuctPath before = p;
  const double span = 13.4;
  blend_path_start(p, Eigen::Vector3d::UnitZ(), span);
  EXPECT_EQ(p.entry_tangent, Eigen::Vector3d::UnitZ());
  EXPECT_LE((p.points_mm.front() - before.points_mm.front()).norm(), 1e-12);
  for (std::size_t i = 0; i < p.points_mm.size(); ++i) {
    const double s = before.arc_mm[i];
    const double w = s < span ? 0.5 * (1.0 + std::cos(std::numbers::pi * s / span)) : 0.0;
    const Eigen::Vector3d on_line = before.points_mm.front() + s * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d expected = before.points_mm[i] + w * (on_line - before.points_mm[i]);
    EXPECT_LE((p.points_mm[i] - expected).norm(), 1e-12) << i;
    if (i > 0) {
      EXPECT_GT(p.arc_mm[i], p.arc_mm[i - 1]);
    }
  }
  const Eigen::Vector3d first = (p.points_mm[1] - p.points_mm[0]).normalized();
  EXPECT_LT(std::acos(std::min(1.0, first.z())) * 180.0 / std::numbers::pi, 1.0);
  // A path already on the line is left as it is.
  DuctPath straight = before;
  for (std::size_t i = 0; i < straight.points_mm.size(); ++i) straight.points_mm[i] = Eigen::Vector3d(0, 0, 0.5 * i);
  for (std::size_t i = 0; i < straight.points_mm.size(); ++i) straight.arc_mm[i] = 0.5 * i;
  const DuctPath straight_before = straight;
  blend_path_start(straight, Eigen::Vector3d::UnitZ(), span);
  for (std::size_t i = 0; i < straight.points_mm.size(); ++i)
    EXPECT_LE((straight.points_mm[i] - straight_before.points_mm[i]).norm(), 1e-12) << i;
}
