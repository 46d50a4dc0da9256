// The centreline comparison metrics against analytic configurations: parallel lines at a known
// offset, partial coverage (overlap counted by hand), radius and length errors, node exclusion,
// clipping to the reference's extent, exact point-to-segment distances between sparse vertices,
// branch and bifurcation counts.
#include <gtest/gtest.h>

#include <cmath>

#include "stages/centreline/metrics.hpp"

namespace endoproto {
namespace {

// A straight branch from a to b with `n` segments and a constant radius.
CentrelineBranch segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n, double r, int s, int e) {
  CentrelineBranch br;
  br.start_node = s;
  br.end_node = e;
  for (int i = 0; i <= n; ++i) {
    CentrelinePoint p;
    p.position_mm = a + (double(i) / n) * (b - a);
    p.radius_mm = r;
    br.points.push_back(p);
  }
  return br;
}

Centreline line(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n, double r) {
  Centreline c;
  c.nodes.push_back({a, NodeKind::Source});
  c.nodes.push_back({b, NodeKind::End});
  c.branches.push_back(segment(a, b, n, r, 0, 1));
  return c;
}

CentrelineMetricsOptions no_zones() {
  CentrelineMetricsOptions o;
  o.node_exclusion_radii = 0.0;
  return o;
}

TEST(CentrelineMetrics, ParallelLinesAtAKnownOffset) {
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 20, 1.0);
  const Centreline ours = line({0, 0.3, 0}, {10, 0.3, 0}, 7, 1.0);
  const CentrelineMetrics m = compare_centrelines(ours, ref, no_zones());
  // Truth: every point is 0.3 mm from the other line.
  EXPECT_NEAR(m.ours_to_reference.mean_mm, 0.3, 1e-9);
  EXPECT_NEAR(m.ours_to_reference.max_mm, 0.3, 1e-9);
  EXPECT_NEAR(m.reference_to_ours.mean_mm, 0.3, 1e-9);
  EXPECT_NEAR(m.reference_to_ours.rms_mm, 0.3, 1e-9);
  EXPECT_DOUBLE_EQ(m.overlap, 1.0);
  // Resampled every 0.1 mm: 101 points on each 10 mm line, whatever their vertex counts.
  EXPECT_EQ(m.points_ours, 101u);
  EXPECT_EQ(m.points_reference, 101u);
  // Beyond the reference radius: no hit at all.
  const Centreline far = line({0, 1.5, 0}, {10, 1.5, 0}, 7, 1.0);
  EXPECT_DOUBLE_EQ(compare_centrelines(far, ref, no_zones()).overlap, 0.0);
}

TEST(CentrelineMetrics, OverlapOfAPartialCentreline) {
  // Ours covers the first half of a 10 mm reference of radius 1.05 mm. Truth: all 51 of our
  // points are hits; reference points with x <= 5 + 1.05 (61 of 101) are hits.
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 10, 1.05);
  const Centreline ours = line({0, 0, 0}, {5, 0, 0}, 5, 1.05);
  const CentrelineMetrics m = compare_centrelines(ours, ref, no_zones());
  EXPECT_EQ(m.hits_ours, 51u);
  EXPECT_EQ(m.hits_reference, 61u);
  EXPECT_NEAR(m.overlap, (51.0 + 61.0) / (51.0 + 101.0), 1e-12);
  EXPECT_NEAR(m.reference_to_ours.max_mm, 5.0, 1e-9);
  EXPECT_NEAR(m.reference_to_ours.mean_mm, (0.1 * (1 + 50) * 50 / 2.0) / 101.0, 1e-9);  // 0.1 + ... + 5.0
}

TEST(CentrelineMetrics, ExactPointToSegmentDistanceBetweenSparseVertices) {
  // A reference of one 10 mm segment sampled coarsely (1 mm): a query 0.2 mm off it between
  // samples is 0.2 mm from the segment, not the 0.54 mm to the nearest sample.
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 1, 1.0);
  Centreline ours;
  ours.nodes = {{{0.5, 0.2, 0}, NodeKind::Source}, {{0.5, 0.2, 0.0}, NodeKind::End}};
  CentrelineBranch b;
  b.start_node = 0;
  b.end_node = 1;
  CentrelinePoint p;
  p.position_mm = {0.5, 0.2, 0.0};
  p.radius_mm = 1.0;
  b.points = {p};
  ours.branches = {b};
  CentrelineMetricsOptions o = no_zones();
  o.sample_step_mm = 1.0;
  const CentrelineMetrics m = compare_centrelines(ours, ref, o);
  EXPECT_NEAR(m.ours_to_reference.max_mm, 0.2, 1e-9);
}

TEST(CentrelineMetrics, RadiusAndLengthErrors) {
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 10, 1.0);
  const Centreline ours = line({0, 0, 0}, {9, 0, 0}, 9, 1.1);
  const CentrelineMetrics m = compare_centrelines(ours, ref, no_zones());
  // Truth: +10 % everywhere; the end 1 mm short of a 10 mm path.
  EXPECT_NEAR(m.radius_error_mean, 0.1, 1e-9);
  EXPECT_NEAR(m.radius_error_max, 0.1, 1e-9);
  EXPECT_NEAR(m.radius_bias, 0.1, 1e-9);
  ASSERT_EQ(m.end_lengths.size(), 1u);
  EXPECT_NEAR(m.end_lengths[0].reference_mm, 10.0, 1e-12);
  EXPECT_NEAR(m.end_lengths[0].ours_mm, 9.0, 1e-12);
  EXPECT_NEAR(m.end_lengths[0].end_gap_mm, 1.0, 1e-12);
  EXPECT_NEAR(m.length_error_mean_mm, 1.0, 1e-12);
  EXPECT_NEAR(m.length_ours_mm, 9.0, 1e-12);
  EXPECT_NEAR(m.length_reference_mm, 10.0, 1e-12);
}

TEST(CentrelineMetrics, NodeZonesLeaveOutTheEnds) {
  // Ours bends 0.4 mm away within 0.5 mm of the reference's end (radius 1: inside its zone).
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 10, 1.0);
  Centreline ours = line({0, 0, 0}, {9.5, 0, 0}, 19, 1.0);
  CentrelinePoint tail;
  tail.position_mm = {10.0, 0.4, 0.0};
  tail.radius_mm = 1.0;
  ours.branches[0].points.push_back(tail);
  ours.nodes[1].position_mm = tail.position_mm;
  CentrelineMetricsOptions o;
  o.node_exclusion_radii = 1.0;
  const CentrelineMetrics m = compare_centrelines(ours, ref, o);
  EXPECT_NEAR(m.ours_to_reference.max_mm, 0.4, 1e-9);
  EXPECT_NEAR(m.ours_to_reference_core.max_mm, 0.0, 1e-12);
  EXPECT_LT(m.ours_to_reference_core.count, m.ours_to_reference.count);
}

TEST(CentrelineMetrics, ClipToTheReferenceExtent) {
  // Ours runs 2 mm beyond both ends of the reference (as a line that runs to the true end does
  // beyond VMTK's): clipped, those points do not count.
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 10, 1.0);
  const Centreline ours = line({-2, 0, 0}, {12, 0, 0}, 14, 1.0);
  CentrelineMetricsOptions o = no_zones();
  EXPECT_NEAR(compare_centrelines(ours, ref, o).ours_to_reference.max_mm, 2.0, 1e-9);
  o.clip_to_reference = true;
  const CentrelineMetrics m = compare_centrelines(ours, ref, o);
  EXPECT_NEAR(m.ours_to_reference.max_mm, 0.0, 1e-12);
  EXPECT_EQ(m.points_ours, 101u);
  EXPECT_DOUBLE_EQ(m.overlap, 1.0);
}

TEST(CentrelineMetrics, TopologyCounts) {
  // A Y (3 branches, 1 bifurcation, 2 ends) against a raw two-polyline reference sharing the
  // trunk (2 branches, 0 bifurcations): same lines, so distances are zero.
  Centreline y;
  y.nodes = {{{0, 0, 0}, NodeKind::Source}, {{0, 0, 5}, NodeKind::Bifurcation}, {{-3, 0, 9}, NodeKind::End},
             {{3, 0, 9}, NodeKind::End}};
  y.branches = {segment({0, 0, 0}, {0, 0, 5}, 5, 1.0, 0, 1), segment({0, 0, 5}, {-3, 0, 9}, 5, 1.0, 1, 2),
                segment({0, 0, 5}, {3, 0, 9}, 5, 1.0, 1, 3)};
  Centreline raw;
  raw.nodes = {{{0, 0, 0}, NodeKind::Source}, {{-3, 0, 9}, NodeKind::End}, {{3, 0, 9}, NodeKind::End}};
  for (const double x : {-3.0, 3.0}) {
    CentrelineBranch b = segment({0, 0, 0}, {0, 0, 5}, 5, 1.0, 0, x < 0 ? 1 : 2);
    const CentrelineBranch tail = segment({0, 0, 5}, {x, 0, 9}, 5, 1.0, 0, 0);
    b.points.insert(b.points.end(), tail.points.begin() + 1, tail.points.end());
    raw.branches.push_back(b);
  }
  const CentrelineMetrics m = compare_centrelines(y, raw, no_zones());
  EXPECT_EQ(m.branches_ours, 3);
  EXPECT_EQ(m.branches_reference, 2);
  EXPECT_EQ(m.bifurcations_ours, 1);
  EXPECT_EQ(m.bifurcations_reference, 0);
  EXPECT_EQ(m.ends_ours, 2);
  EXPECT_EQ(m.ends_reference, 2);
  EXPECT_NEAR(m.ours_to_reference.max_mm, 0.0, 1e-9);
  EXPECT_NEAR(m.reference_to_ours.max_mm, 0.0, 1e-9);
  // Truth: both source -> end paths are 5 + 5 mm long in both.
  ASSERT_EQ(m.end_lengths.size(), 2u);
  for (const EndLength& e : m.end_lengths) EXPECT_NEAR(e.ours_mm - e.reference_mm, 0.0, 1e-9);
}

TEST(CentrelineMetrics, EmptyCentrelinesDoNotCrash) {
  const Centreline ref = line({0, 0, 0}, {10, 0, 0}, 10, 1.0);
  const Centreline empty;
  const CentrelineMetrics a = compare_centrelines(empty, ref);
  EXPECT_EQ(a.points_ours, 0u);
  EXPECT_DOUBLE_EQ(a.overlap, 0.0);
  const CentrelineMetrics b = compare_centrelines(ref, empty);
  EXPECT_EQ(b.points_reference, 0u);
  EXPECT_TRUE(std::isnan(b.ours_to_reference.mean_mm));
}

}  // namespace
}  // namespace endoproto
