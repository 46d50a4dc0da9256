// The centreline stage's options and end handling on analytic ducts: given source and targets,
// mesh caps and flat crops (the line runs to the true end), blind side branches (TEASAR tips),
// pruning of spurious branches, the output step and the report's per-branch geometry.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <numbers>

#include "stages/centreline/extract_centreline.hpp"
#include "stages/centreline/metrics.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"

namespace endoproto {
namespace {

using testing::GridSpec;
using testing::Tube;

Tube line_tube(const Eigen::Vector3d& from, const Eigen::Vector3d& dir, double length, double r) {
  const Eigen::Vector3d d = dir.normalized();
  return testing::make_tube([&](double t) -> Eigen::Vector3d { return from + t * d; }, [&](double) { return r; },
                            0.0, length);
}

int count_kind(const Centreline& c, NodeKind k) {
  int n = 0;
  for (const auto& node : c.nodes) n += node.kind == k;
  return n;
}

// Truth: a Y of straight tubes (trunk radius 2.5 mm along +z to the origin, branches of 2 and
// 1.5 mm at -35 and +40 degrees), in a 48 x 20 x 56 mm box.
struct Y {
  GridSpec spec;
  DistanceGrid grid;
  std::vector<Tube> tubes;
};
Y make_y() {
  Y y;
  y.spec.size = {96, 40, 112};
  y.spec.centre_mm = {0.0, 0.0, 2.0};
  y.tubes = {line_tube({0, 0, -60}, {0, 0, 1}, 60.0, 2.5),
             line_tube({0, 0, 0}, {std::sin(-35.0 * std::numbers::pi / 180), 0, std::cos(35.0 * std::numbers::pi / 180)}, 60.0, 2.0),
             line_tube({0, 0, 0}, {std::sin(40.0 * std::numbers::pi / 180), 0, std::cos(40.0 * std::numbers::pi / 180)}, 60.0, 1.5)};
  y.grid = testing::make_grid(y.spec, y.tubes);
  return y;
}

TEST(CentrelineOptions, GivenSourceAndTargetsEndExactlyThere) {
  const Y y = make_y();
  CentrelineOptions o;
  o.source_mm = Eigen::Vector3d(0.3, -0.2, -18.0);
  const Eigen::Vector3d t1 = Eigen::Vector3d(-0.5736, 0, 0.8192) * 20.0 + Eigen::Vector3d(0.2, 0.1, 0.0);
  const Eigen::Vector3d t2 = Eigen::Vector3d(0.6428, 0, 0.7660) * 18.0;
  o.targets_mm = {t1, t2};
  const CentrelineResult r = extract_centreline(y.grid, o);
  const Centreline& c = r.centreline;
  ASSERT_EQ(c.branches.size(), 3u);
  EXPECT_EQ(count_kind(c, NodeKind::Bifurcation), 1);
  EXPECT_EQ(count_kind(c, NodeKind::End), 2);
  // Truth: the points given (exactly, to rounding).
  ASSERT_GE(c.source_node(), 0);
  EXPECT_LT((c.nodes[c.source_node()].position_mm - *o.source_mm).norm(), 1e-9);
  int matched = 0;
  for (const auto& n : c.nodes)
    if (n.kind == NodeKind::End) matched += (n.position_mm - t1).norm() < 1e-9 || (n.position_mm - t2).norm() < 1e-9;
  EXPECT_EQ(matched, 2);
  // Truth: arc length runs from 0 at the source and grows along every branch.
  for (const auto& b : c.branches)
    for (std::size_t i = 1; i < b.points.size(); ++i) EXPECT_GT(b.points[i].arc_mm, b.points[i - 1].arc_mm);
}

TEST(CentrelineOptions, SourceInsideATubeGivesTwoBranchesFromIt) {
  GridSpec s;
  s.size = {40, 40, 100};
  const Tube tube = line_tube({0, 0, -40}, {0.1, 0.05, 1}, 80.0, 2.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  CentrelineOptions o;
  // On the axis at z = 2 (the axis is (0, 0, -40) + s (0.1, 0.05, 1)), 0.3 mm off it.
  o.source_mm = Eigen::Vector3d(4.2 + 0.3, 2.1, 2.0);
  const CentrelineResult r = extract_centreline(grid, o);
  // Truth: the tube runs on both sides of the source to an opening each.
  ASSERT_EQ(r.centreline.branches.size(), 2u);
  EXPECT_EQ(count_kind(r.centreline, NodeKind::End), 2);
  EXPECT_EQ(count_kind(r.centreline, NodeKind::Bifurcation), 0);
  for (const auto& b : r.centreline.branches) EXPECT_EQ(b.start_node, r.centreline.source_node());
  const CentrelineMetrics m =
      compare_centrelines(r.centreline, testing::truth_single(testing::clip_to_box(tube, grid.geometry)));
  EXPECT_LE(m.ours_to_reference_core.max_mm, 0.5);  // one voxel
}

// A cylinder closed by flat ends inside a grid padded well beyond them: the line must run to the
// end planes (z = +-20 mm) and keep the tube's radius up to them, with the caps flagged in a
// mesh or found as flat crops without one.
struct Capped {
  DistanceGrid grid;
  SurfaceMesh caps;
};
Capped make_capped(double r, double half_length) {
  Capped c;
  GridSpec s;
  s.size = {40, 40, 100};
  c.grid = testing::make_grid_from(s, [&](const Eigen::Vector3d& x) {
    return testing::capped_cylinder(x - Eigen::Vector3d(0.1, -0.15, 0.0), r, half_length);
  });
  // Two disc fans, counter-clockwise seen from outside, labelled as caps.
  for (const double side : {-1.0, 1.0}) {
    const std::int32_t centre = static_cast<std::int32_t>(c.caps.vertices.size());
    c.caps.vertices.emplace_back(0.1, -0.15, side * half_length);
    constexpr int kRim = 32;
    for (int k = 0; k < kRim; ++k) {
      const double th = 2.0 * std::numbers::pi * k / kRim;
      c.caps.vertices.emplace_back(0.1 + r * std::cos(th), -0.15 + r * std::sin(th), side * half_length);
    }
    for (int k = 0; k < kRim; ++k) {
      const std::int32_t a = centre + 1 + k, b = centre + 1 + (k + 1) % kRim;
      c.caps.faces.push_back(side > 0 ? std::array<std::int32_t, 3>{centre, a, b} : std::array<std::int32_t, 3>{centre, b, a});
      c.caps.face_labels.push_back(1);
    }
  }
  return c;
}

void expect_runs_to_caps(const CentrelineResult& r, double r_tube, double half_length) {
  ASSERT_EQ(r.centreline.branches.size(), 1u);
  const auto& pts = r.centreline.branches[0].points;
  const Eigen::Vector3d a = pts.front().position_mm, b = pts.back().position_mm;
  const Eigen::Vector3d lo = a.z() < b.z() ? a : b, hi = a.z() < b.z() ? b : a;
  // Truth: the end planes' centres, within a quarter voxel (0.125 mm).
  EXPECT_LT((lo - Eigen::Vector3d(0.1, -0.15, -half_length)).norm(), 0.125);
  EXPECT_LT((hi - Eigen::Vector3d(0.1, -0.15, half_length)).norm(), 0.125);
  // Truth: the tube's radius, up to the ends, within 5 %.
  EXPECT_NEAR(pts.front().radius_mm, r_tube, 0.05 * r_tube);
  EXPECT_NEAR(pts.back().radius_mm, r_tube, 0.05 * r_tube);
}

TEST(CentrelineOptions, MeshCapsMarkOpeningsOfAPaddedGrid) {
  const Capped c = make_capped(3.0, 20.0);
  const CentrelineResult r = extract_centreline(c.grid, {}, &c.caps);
  expect_runs_to_caps(r, 3.0, 20.0);
  int caps = 0;
  for (const auto& e : r.report.ends) caps += e.kind == EndKind::Cap;
  EXPECT_EQ(caps, 2);
}

TEST(CentrelineOptions, FlatCropWithoutMeshRunsToItsPlane) {
  const Capped c = make_capped(3.0, 20.0);
  const CentrelineResult r = extract_centreline(c.grid);
  expect_runs_to_caps(r, 3.0, 20.0);
}

TEST(CentrelineOptions, CapFarFromTheLumenIsIgnoredWithANote) {
  Capped c = make_capped(3.0, 20.0);
  for (auto& v : c.caps.vertices) v.x() += 40.0;  // beyond the grid
  const CentrelineResult r = extract_centreline(c.grid, {}, &c.caps);
  EXPECT_EQ(r.centreline.branches.size(), 1u);
  ASSERT_FALSE(r.report.notes.empty());
  EXPECT_NE(r.report.notes[0].find("no lumen voxel"), std::string::npos);
}

TEST(CentrelineOptions, BlindSideBranchIsFoundAndEndsAtItsCapCentre) {
  // Trunk radius 2.5 mm through the grid along z; a side branch of radius 1.5 mm from the
  // origin at 60 degrees from the trunk, 12 mm long, closed by a round cap (its truth ends at
  // the cap's centre, (12 sin 60, 0, 12 cos 60)).
  GridSpec s;
  s.size = {64, 40, 100};
  s.centre_mm = {6.0, 0.0, 0.0};
  const Eigen::Vector3d dir(std::sin(std::numbers::pi / 3), 0.0, std::cos(std::numbers::pi / 3));
  const std::vector<Tube> tubes = {line_tube({0, 0, -40}, {0, 0, 1}, 80.0, 2.5), line_tube({0, 0, 0}, dir, 12.0, 1.5)};
  const DistanceGrid grid = testing::make_grid(s, tubes);
  const CentrelineResult r = extract_centreline(grid);
  const Centreline& c = r.centreline;
  EXPECT_EQ(c.branches.size(), 3u);
  EXPECT_EQ(count_kind(c, NodeKind::Bifurcation), 1);
  const Eigen::Vector3d tip = 12.0 * dir;
  double best = INFINITY;
  for (const auto& n : c.nodes)
    if (n.kind == NodeKind::End) best = std::min(best, (n.position_mm - tip).norm());
  EXPECT_LT(best, 0.5);  // one voxel
  // The trunk beyond its junction: within a voxel of the axis x = y = 0.
  for (const auto& b : c.branches)
    for (const auto& p : b.points)
      if (std::abs(p.position_mm.z()) > 5.0 && p.position_mm.x() < 1.0) {
        EXPECT_LT(std::hypot(p.position_mm.x(), p.position_mm.y()), 0.5);
      }
}

TEST(CentrelineOptions, BumpOnTheWallIsPruned) {
  // A sphere of radius 2 mm centred on the wall of a 2.5 mm tube: its far side (4.5 mm from the
  // axis) lies beyond the spheres that cover the trunk, so it is found as a blind tip, but its
  // branch is shorter than two radii of the trunk: pruned, one branch left.
  GridSpec s;
  s.size = {40, 40, 100};
  const Tube trunk = line_tube({0, 0, -40}, {0, 0, 1}, 80.0, 2.5);
  DistanceGrid grid = testing::make_grid(s, {trunk});
  const ImageGeometry& g = grid.geometry;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const Eigen::Vector3d x = g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        const float bump = static_cast<float>((x - Eigen::Vector3d(2.5, 0.0, 3.0)).norm() - 2.0);
        float& v = grid.distance_mm[static_cast<std::size_t>(g.linear_index(i, j, k))];
        v = std::min(v, bump);
      }
  const CentrelineResult r = extract_centreline(grid);
  EXPECT_EQ(r.centreline.branches.size(), 1u);
  int pruned = 0;
  for (const auto& e : r.report.ends) pruned += !e.used && e.kind == EndKind::Blind;
  EXPECT_GE(pruned, 1);
  EXPECT_GE(r.report.pruned_branches, 1);
}

TEST(CentrelineOptions, StepSetsThePointSpacing) {
  GridSpec s;
  s.size = {72, 40, 128};
  const Tube tube = testing::s_curve(12.0, 0.8, 30.0, 2.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  for (const double step : {0.25, 1.0}) {
    CentrelineOptions o;
    o.step_mm = step;
    const CentrelineResult r = extract_centreline(grid, o);
    ASSERT_EQ(r.centreline.branches.size(), 1u);
    const auto& pts = r.centreline.branches[0].points;
    // Truth: uniform spacing length / round(length / step), so within half a step of `step`.
    double length = 0.0;
    for (std::size_t i = 1; i < pts.size(); ++i) {
      const double d = (pts[i].position_mm - pts[i - 1].position_mm).norm();
      length += d;
      EXPECT_NEAR(d, step, 0.5 * step);
      EXPECT_NEAR(pts[i].tangent.norm(), 1.0, 1e-9);
    }
    EXPECT_NEAR(pts.back().arc_mm, length, 1e-9);
  }
}

TEST(CentrelineOptions, ReportGivesLengthTortuosityAndCurvature) {
  GridSpec s;
  s.size = {72, 40, 128};
  const double rho = 12.0, angle = 0.8;
  const Tube tube = testing::s_curve(rho, angle, 30.0, 2.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  ASSERT_EQ(r.report.branches.size(), 1u);
  const BranchStatistics& b = r.report.branches[0];
  const Tube clipped = testing::clip_to_box(tube, grid.geometry);
  double length = 0.0;
  for (std::size_t i = 1; i < clipped.points.size(); ++i) length += (clipped.points[i] - clipped.points[i - 1]).norm();
  // Truth: the clipped curve's length (within a voxel), its chord, and the arcs' curvature 1/rho
  // (the largest discrete curvature within 10 %).
  EXPECT_NEAR(b.length_mm, length, 0.5);
  const double chord = (clipped.points.back() - clipped.points.front()).norm();
  EXPECT_NEAR(b.chord_mm, chord, 0.5);
  EXPECT_NEAR(b.tortuosity, length / chord - 1.0, 0.01);
  EXPECT_NEAR(b.curvature_max_per_mm, 1.0 / rho, 0.1 / rho);
  EXPECT_NEAR(b.radius_mean_mm, 2.0, 0.1);
  EXPECT_GT(r.report.total_s, 0.0);
  EXPECT_FALSE(r.report.timings_s.empty());
}

}  // namespace
}  // namespace endoproto
