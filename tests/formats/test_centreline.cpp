// Centreline graph helpers: node building, arc length, tangents, validation, frame flip.
// Truths are analytic (straight lines, circles, lengths of hand-made polylines).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "formats/centreline.hpp"
#include "formats/error.hpp"

using namespace endoproto;
using Eigen::Vector3d;

namespace {

// n+1 evenly spaced points from a to b, radius r.
std::vector<CentrelinePoint> segment(const Vector3d& a, const Vector3d& b, int n, double r = 1.0) {
  std::vector<CentrelinePoint> pts;
  for (int i = 0; i <= n; ++i) {
    CentrelinePoint p;
    p.position_mm = a + (b - a) * (static_cast<double>(i) / n);
    p.radius_mm = r;
    pts.push_back(p);
  }
  return pts;
}

CentrelineBranch branch(std::vector<CentrelinePoint> pts) {
  CentrelineBranch b;
  b.points = std::move(pts);
  return b;
}

// Trunk along +z from the origin (10 mm), then two children of 5*sqrt(2) mm each.
Centreline y_graph() {
  Centreline c;
  c.branches.push_back(branch(segment({0, 0, 0}, {0, 0, 10}, 10, 4.0)));
  c.branches.push_back(branch(segment({0, 0, 10}, {5, 0, 15}, 7, 2.5)));
  c.branches.push_back(branch(segment({0, 0, 10}, {-5, 0, 15}, 5, 2.0)));
  return c;
}

int count_kind(const Centreline& c, NodeKind k) {
  int n = 0;
  for (const auto& node : c.nodes) n += node.kind == k;
  return n;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Centreline, YGraphHasSourceOneBifurcationTwoEnds) {
  Centreline c = y_graph();
  build_nodes(c);
  ASSERT_EQ(c.nodes.size(), 4u);
  EXPECT_EQ(count_kind(c, NodeKind::Source), 1);
  EXPECT_EQ(count_kind(c, NodeKind::Bifurcation), 1);
  EXPECT_EQ(count_kind(c, NodeKind::End), 2);
  const int s = c.source_node();
  ASSERT_GE(s, 0);
  EXPECT_EQ(c.nodes[s].position_mm, Vector3d(0, 0, 0));
  EXPECT_EQ(c.branches[0].start_node, s);
  const int bif = c.branches[0].end_node;
  EXPECT_EQ(c.nodes[bif].kind, NodeKind::Bifurcation);
  EXPECT_EQ(c.branches[1].start_node, bif);
  EXPECT_EQ(c.branches[2].start_node, bif);
  EXPECT_NE(c.branches[1].end_node, c.branches[2].end_node);
  EXPECT_EQ(c.nodes[c.branches[1].end_node].kind, NodeKind::End);
  EXPECT_EQ(c.point_count(), 11u + 8u + 6u);
}

TEST(Centreline, ChildArcsStartAtTheTrunkEndArc) {
  Centreline c = y_graph();
  build_nodes(c);
  // Truth: trunk length 10 mm, each child 5*sqrt(2) mm; tolerance: summation rounding.
  const double tol = 1e-12;
  EXPECT_NEAR(c.branches[0].points.front().arc_mm, 0.0, tol);
  EXPECT_NEAR(c.branches[0].points.back().arc_mm, 10.0, tol);
  for (int b : {1, 2}) {
    EXPECT_NEAR(c.branches[b].points.front().arc_mm, 10.0, tol);
    EXPECT_NEAR(c.branches[b].points.back().arc_mm, 10.0 + 5.0 * std::sqrt(2.0), tol);
  }
}

TEST(Centreline, GrandchildArcChainsThroughTwoLevels) {
  // Source -> A (10 mm), A -> B (3 mm), B -> end (4 mm), with the deepest branch listed first
  // after the trunk so that one pass in index order could not resolve it.
  Centreline c;
  c.branches.push_back(branch(segment({0, 0, 0}, {0, 0, 10}, 10)));
  c.branches.push_back(branch(segment({0, 3, 10}, {0, 3, 14}, 4)));
  c.branches.push_back(branch(segment({0, 0, 10}, {0, 3, 10}, 3)));
  c.branches.push_back(branch(segment({0, 0, 10}, {3, 0, 10}, 3)));
  build_nodes(c);
  EXPECT_NEAR(c.branches[2].points.front().arc_mm, 10.0, 1e-12);
  EXPECT_NEAR(c.branches[1].points.front().arc_mm, 13.0, 1e-12);
  EXPECT_NEAR(c.branches[1].points.back().arc_mm, 17.0, 1e-12);
}

TEST(Centreline, StraightLineTangentsAreExact) {
  // Unevenly spaced samples on a line: every difference is parallel to the line.
  const Vector3d dir = Vector3d(1, 2, 2) / 3.0;
  Centreline c;
  CentrelineBranch b;
  double s = 0.0;
  for (int i = 0; i < 20; ++i) {
    CentrelinePoint p;
    p.position_mm = Vector3d(5, -3, 7) + s * dir;
    b.points.push_back(p);
    s += 0.3 + 0.1 * (i % 3);
  }
  c.branches.push_back(b);
  build_nodes(c);
  for (const auto& p : c.branches[0].points) {
    EXPECT_NEAR((p.tangent - dir).norm(), 0.0, 1e-14) << p.position_mm.transpose();
    EXPECT_NEAR(p.tangent.norm(), 1.0, 1e-14);
  }
}

TEST(Centreline, RepeatedSamplesAreSkipped) {
  // VMTK centrelines contain repeated points; the tangent there and at the ends must still be
  // the line's direction, and the arc must not jump.
  Centreline c;
  auto pts = segment({0, 0, 0}, {0, 6, 0}, 6);
  pts.insert(pts.begin() + 3, pts[3]);
  pts.insert(pts.begin(), pts.front());
  pts.push_back(pts.back());
  c.branches.push_back(branch(pts));
  build_nodes(c);
  for (const auto& p : c.branches[0].points) EXPECT_NEAR((p.tangent - Vector3d(0, 1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(c.branches[0].points.back().arc_mm, 6.0, 1e-12);
  EXPECT_EQ(c.nodes.size(), 2u);
}

TEST(Centreline, SampledCircleTangentsMatchTheAnalyticTangent) {
  // Arc of radius 20 mm over 1 rad in 1000 steps (1e-3 rad). Central differences on an even
  // sampling are parallel to the true tangent; the one-sided ends are off by half a step
  // (5e-4 rad). Tolerance: 1e-3 for all points (the stated bound), 1e-9 inside.
  const double R = 20.0;
  const int n = 1000;
  Centreline c;
  CentrelineBranch b;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    CentrelinePoint p;
    p.position_mm = Vector3d(R * std::cos(t), R * std::sin(t), 3.0);
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  build_nodes(c);
  const auto& pts = c.branches[0].points;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const Vector3d truth(-std::sin(t), std::cos(t), 0.0);
    const double err = (pts[i].tangent - truth).norm();
    EXPECT_LT(err, 1e-3) << i;
    if (i > 0 && i < n) {
      EXPECT_LT(err, 1e-9) << i;
    }
  }
  // Chord sum vs arc: R * 1 rad * (1 - h^2/24) with h = 1e-3.
  EXPECT_NEAR(pts.back().arc_mm, R, 1e-5);
}

TEST(Centreline, RawVmtkOverlappingPolylinesStayTwoBranchesSharingTheSource) {
  // Two polylines repeating the same trunk point for point, then diverging: the VMTK form.
  auto trunk = segment({0, 0, 0}, {0, 0, 10}, 10, 5.0);
  auto left = trunk, right = trunk;
  auto l = segment({0, 0, 10}, {5, 0, 15}, 5, 3.0);
  auto r = segment({0, 0, 10}, {-5, 0, 15}, 5, 3.0);
  left.insert(left.end(), l.begin() + 1, l.end());
  right.insert(right.end(), r.begin() + 1, r.end());
  Centreline c;
  c.branches.push_back(branch(left));
  c.branches.push_back(branch(right));
  build_nodes(c);
  ASSERT_EQ(c.branches.size(), 2u);
  ASSERT_EQ(c.nodes.size(), 3u);
  const int s = c.source_node();
  ASSERT_GE(s, 0);
  EXPECT_EQ(c.branches[0].start_node, s);
  EXPECT_EQ(c.branches[1].start_node, s);
  EXPECT_EQ(count_kind(c, NodeKind::End), 2);
  EXPECT_EQ(count_kind(c, NodeKind::Bifurcation), 0);
  EXPECT_EQ(c.branches[0].points.size(), 16u);
  for (const auto& b : c.branches) {
    EXPECT_NEAR(b.points.front().arc_mm, 0.0, 1e-12);
    EXPECT_NEAR(b.points.back().arc_mm, 10.0 + 5.0 * std::sqrt(2.0), 1e-12);
  }
}

TEST(Centreline, ReversedBranchIsTurnedAwayFromTheSource) {
  Centreline c = y_graph();
  auto& pts = c.branches[2].points;
  std::reverse(pts.begin(), pts.end());
  build_nodes(c);
  EXPECT_EQ(c.branches[2].points.front().position_mm, Vector3d(0, 0, 10));
  EXPECT_EQ(c.branches[2].start_node, c.branches[0].end_node);
  EXPECT_NEAR(c.branches[2].points.front().arc_mm, 10.0, 1e-12);
  EXPECT_NEAR((c.branches[2].points.back().tangent - Vector3d(-1, 0, 1).normalized()).norm(), 0.0, 1e-12);
}

TEST(Centreline, NodesMergeWithinTheTolerance) {
  Centreline c = y_graph();
  c.branches[1].points.front().position_mm += Vector3d(4e-4, 0, 0);
  Centreline loose = c, tight = c;
  build_nodes(loose, 1e-3);
  build_nodes(tight, 1e-4);
  EXPECT_EQ(loose.nodes.size(), 4u);
  EXPECT_EQ(tight.nodes.size(), 5u);
  // Unmerged, branch 1 is disconnected from the source: it starts at 0.
  EXPECT_NEAR(tight.branches[1].points.front().arc_mm, 0.0, 0.0);
}

TEST(Centreline, TwoEndedJointIsPassThroughBifurcation) {
  Centreline c;
  c.branches.push_back(branch(segment({0, 0, 0}, {0, 0, 4}, 4)));
  c.branches.push_back(branch(segment({0, 0, 4}, {0, 3, 4}, 3)));
  build_nodes(c);
  ASSERT_EQ(c.nodes.size(), 3u);
  EXPECT_EQ(c.nodes[c.branches[0].end_node].kind, NodeKind::Bifurcation);
  EXPECT_EQ(c.nodes[c.branches[1].end_node].kind, NodeKind::End);
  EXPECT_NEAR(c.branches[1].points.back().arc_mm, 7.0, 1e-12);
}

TEST(Centreline, SideBranchFromTheMiddleOfTheTrunk) {
  // A side branch starting at trunk sample 6 (z = 6): its node is a Bifurcation and its arc
  // starts at 6 mm.
  Centreline c;
  c.branches.push_back(branch(segment({0, 0, 0}, {0, 0, 10}, 10)));
  c.branches.push_back(branch(segment({0, 0, 6}, {4, 0, 6}, 4)));
  build_nodes(c);
  EXPECT_EQ(c.nodes[c.branches[1].start_node].kind, NodeKind::Bifurcation);
  EXPECT_EQ(c.nodes[c.branches[0].end_node].kind, NodeKind::End);
  EXPECT_NEAR(c.branches[1].points.front().arc_mm, 6.0, 1e-12);
  EXPECT_NEAR(c.branches[1].points.back().arc_mm, 10.0, 1e-12);
}

TEST(Centreline, RecomputeAloneKeepsTheGraph) {
  Centreline c = y_graph();
  build_nodes(c);
  const auto nodes = c.nodes;
  for (auto& b : c.branches)
    for (auto& p : b.points) p.arc_mm = -1, p.tangent.setZero();
  recompute_arc_and_tangents(c);
  EXPECT_EQ(c.nodes.size(), nodes.size());
  EXPECT_NEAR(c.branches[2].points.back().arc_mm, 10.0 + 5.0 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR((c.branches[0].points[3].tangent - Vector3d(0, 0, 1)).norm(), 0.0, 1e-15);
}

TEST(Centreline, RecomputeToleratesNodeIndicesOutOfRange) {
  Centreline c = y_graph();
  c.branches[1].start_node = 99;
  c.branches[2].end_node = -7;
  recompute_arc_and_tangents(c);  // must not crash; unknown starts count from 0
  EXPECT_NEAR(c.branches[1].points.front().arc_mm, 0.0, 0.0);
}

TEST(Centreline, ValidateNamesWhereAndField) {
  Centreline good = y_graph();
  build_nodes(good);
  EXPECT_NO_THROW(validate_centreline(good, "cl.json"));

  Centreline c = good;
  c.branches[1].points[2].position_mm.y() = std::numeric_limits<double>::quiet_NaN();
  std::string m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("cl.json"), std::string::npos) << m;
  EXPECT_NE(m.find("branches[1].points[2].position"), std::string::npos) << m;

  c = good;
  c.branches[2].points[0].radius_mm = -0.5;
  m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("branches[2].points[0].radius_mm"), std::string::npos) << m;

  c = good;
  c.branches[0].points.resize(1);
  m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("branches[0].points"), std::string::npos) << m;

  c = good;
  c.branches[1].end_node = 4;
  m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("branches[1].end_node"), std::string::npos) << m;

  c = good;
  c.nodes[3].position_mm.z() = std::numeric_limits<double>::infinity();
  m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("nodes[3].position"), std::string::npos) << m;

  c = good;
  c.branches[0].points[1].tangent.x() = std::numeric_limits<double>::quiet_NaN();
  m = message_of([&] { validate_centreline(c, "cl.json"); });
  EXPECT_NE(m.find("branches[0].points[1].tangent"), std::string::npos) << m;
}

TEST(Centreline, FrameFlipNegatesXYOfEverythingAndIsItsOwnInverse) {
  Centreline c = y_graph();
  build_nodes(c);
  const Centreline original = c;
  convert_centreline_frame(c, true);
  const auto& p = c.branches[1].points[3];
  const auto& q = original.branches[1].points[3];
  EXPECT_EQ(p.position_mm, Vector3d(-q.position_mm.x(), -q.position_mm.y(), q.position_mm.z()));
  EXPECT_EQ(p.tangent, Vector3d(-q.tangent.x(), -q.tangent.y(), q.tangent.z()));
  EXPECT_EQ(p.radius_mm, q.radius_mm);
  EXPECT_EQ(p.arc_mm, q.arc_mm);
  const auto& n = c.nodes[c.branches[1].end_node].position_mm;
  EXPECT_EQ(n, Vector3d(-5, 0, 15));
  convert_centreline_frame(c, false);
  EXPECT_EQ(c.branches[1].points[3].position_mm, p.position_mm);
  convert_centreline_frame(c, true);
  EXPECT_EQ(c.branches[1].points[3].position_mm, q.position_mm);
  EXPECT_EQ(c.nodes[2].position_mm, original.nodes[2].position_mm);
}

// A one-branch centreline through `points` (radius `radius_mm` everywhere): build_nodes gives
// it its Source, arcs and tangents.
static Centreline one_branch(const std::vector<Eigen::Vector3d>& points, double radius_mm) {
  Centreline c;
  c.branches.emplace_back();
  for (const Eigen::Vector3d& x : points) {
    CentrelinePoint p;
    p.position_mm = x;
    p.radius_mm = radius_mm;
    c.branches[0].points.push_back(p);
  }
  build_nodes(c);
  return c;
}

TEST(Centreline, StartAxisIsTheDuctsNotTheHookOfAnOffAxisSource) {
  // A source given 1 mm off the axis of a straight duct of radius 6.7 mm along +z: the line
  // hooks to the axis in one step, and the first point's tangent lies across the duct (as the
  // aorta sample's does). The axis over two radii is +z within the least-squares tilt of one
  // point 1 mm off among 28 over 13.4 mm: about 1 degree; tolerance 1.5 degrees.
  std::vector<Eigen::Vector3d> hook{Eigen::Vector3d(1.0, 0.0, 0.0)};
  for (int k = 1; k <= 60; ++k) hook.emplace_back(0.0, 0.0, 0.5 * k);
  const Centreline hooked = one_branch(hook, 6.7);
  ASSERT_EQ(source_branch_index(hooked), 0);
  const CentrelineBranch& b = hooked.branches[0];
  ASSERT_GT(std::acos(b.points.front().tangent.dot(Eigen::Vector3d::UnitZ())), 1.0);
  EXPECT_DOUBLE_EQ(branch_start_span_mm(b), 13.4);
  const Eigen::Vector3d axis = branch_start_axis(b);
  EXPECT_NEAR(axis.norm(), 1.0, 1e-12);
  EXPECT_LT(std::acos(std::min(1.0, axis.dot(Eigen::Vector3d::UnitZ()))) * 180.0 / std::numbers::pi, 1.5);

  // On a straight branch it is the branch's direction, into the duct, to round-off; the span of
  // a thin duct is the 2 mm floor.
  const Eigen::Vector3d dir = Eigen::Vector3d(0.3, -0.4, -0.8).normalized();
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k <= 40; ++k) line.push_back(Eigen::Vector3d(5.0, 1.0, -2.0) + 0.5 * k * dir);
  const Centreline straight = one_branch(line, 0.6);
  EXPECT_DOUBLE_EQ(branch_start_span_mm(straight.branches[0]), 2.0);
  EXPECT_LE((branch_start_axis(straight.branches[0]) - dir).norm(), 1e-12);
}

TEST(Centreline, SourceBranchIsTheFirstLeavingTheSource) {
  Centreline c = one_branch({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 5)}, 1.0);
  c.branches.insert(c.branches.begin(), c.branches[0]);
  c.branches[0].start_node = c.branches[0].end_node;  // runs into the source, not out of it
  EXPECT_EQ(source_branch_index(c), 1);
  c.branches[1].points.clear();  // a branch without points is no entry
  EXPECT_EQ(source_branch_index(c), -1);
  c.nodes.clear();
  EXPECT_EQ(source_branch_index(c), -1);
}
