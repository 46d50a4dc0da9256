// The level-1 objective's pieces: the paper's equations 1 and 2, the genome's coding of link
// lengths, and the trajectory's construction from a centreline with its refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/error.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/trajectory.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::testing;

namespace {

// Runs f and returns the FormatError's message, or "" when nothing is thrown.
template <class F>
std::string format_error(F&& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Level1Good, MatchesEquationTwo) {
  // Truth: good = (2/pi)(pi - arctan(k (n - n_max))): 2 at n_max, 3 and 1 in the limits, and
  // good(n_max + a) + good(n_max - a) = 4 (arctan is odd). Tolerance 1e-12.
  for (double k : {0.01, 0.1, 1.0}) {
    EXPECT_NEAR(good_factor(30, 30, k), 2.0, 1e-15);
    EXPECT_NEAR(good_factor(-1e15, 30, k), 3.0, 1e-12);
    EXPECT_NEAR(good_factor(1e15, 30, k), 1.0, 1e-12);
    for (double a : {1.0, 7.0, 25.0}) EXPECT_NEAR(good_factor(30 + a, 30, k) + good_factor(30 - a, 30, k), 4.0, 1e-12);
    for (int n = 1; n < 40; ++n) EXPECT_GT(good_factor(n, 30, k), good_factor(n + 1, 30, k));
  }
  EXPECT_NEAR(good_factor(31, 30, 1.0), 2.0 - 2.0 / std::numbers::pi * std::numbers::pi / 4.0, 1e-12);  // atan 1
}

TEST(Level1Objective, FitnessIsEquationOneOfItsFigures) {
  // Truth: f = good * i * exp(-k dist) with the follower's own figures.
  Level1Settings s;
  const Level1Objective o(s_curve_trajectory(30, 20), s);
  const std::vector<double> lengths = {12, 8, 6, 6, 4, 8, 6, 4, 6, 6, 4, 4, 6, 8, 6, 4, 6, 6, 4, 6, 8};
  const Genome g = o.encode(lengths, "test");
  const Evaluation e = o.evaluate(g, EvaluationContext{});
  const Level1Figures f = o.figures(g, e);
  const FollowResult r = o.follower().follow(lengths, s.follow);
  EXPECT_EQ(f.link_lengths_mm, lengths);
  EXPECT_EQ(f.n_links, 21);
  EXPECT_EQ(f.reached_index, r.reached_index);
  EXPECT_DOUBLE_EQ(f.dist, r.dist);
  EXPECT_NEAR(f.total_length_mm, 128.0, 1e-12);
  EXPECT_NEAR(f.f, good_factor(21, s.n_max, s.k) * r.reached_index * std::exp(-s.k * r.dist), 1e-9);
}

TEST(Level1Objective, GenomeCodesLengthsOnThreeGrayBitsFromTheHead) {
  const Level1Objective o(straight_trajectory(100), Level1Settings{});
  EXPECT_EQ(o.layout().bit_genes, 40);
  EXPECT_EQ(o.layout().bits_per_gene, 3);
  ASSERT_EQ(o.layout().integers.size(), 1u);
  EXPECT_EQ(o.layout().integers[0].min, 1);
  EXPECT_EQ(o.layout().integers[0].max, 40);
  // Round trip of every length, base first.
  const std::vector<double> lengths = {4, 6, 8, 10, 12, 14, 16, 18, 18, 4};
  const Genome g = o.encode(lengths, "test");
  EXPECT_EQ(o.decode(g), lengths);
  EXPECT_EQ(g.integers[0], 10);
  // Gene 0 is the head's link (the last length); lengths one 2 mm step apart differ by one bit.
  for (int c = 0; c < 7; ++c) {
    const Genome a = o.encode(std::vector<double>{4.0 + 2 * c}, "a"), b = o.encode(std::vector<double>{6.0 + 2 * c}, "b");
    int differing = 0;
    for (int k = 0; k < 3; ++k) differing += a.bits[static_cast<std::size_t>(k)] != b.bits[static_cast<std::size_t>(k)];
    EXPECT_EQ(differing, 1) << "codes " << c << " and " << c + 1;
  }
  // Growing the count adds a link at the base: the head's lengths stay.
  Genome grown = g;
  grown.integers[0] = 11;
  const std::vector<double> longer = o.decode(grown);
  ASSERT_EQ(longer.size(), 11u);
  EXPECT_EQ(std::vector<double>(longer.begin() + 1, longer.end()), lengths);
  // Off-grid lengths and too many links are refused, naming the field.
  EXPECT_NE(format_error([&] { o.encode(std::vector<double>{4, 5}, "d.json"); }).find("d.json: links.lengths_mm[1]: 5 mm"),
            std::string::npos);
  EXPECT_NE(format_error([&] { o.encode(std::vector<double>(41, 4.0), "d.json"); }).find("d.json: links.lengths_mm"),
            std::string::npos);
}

TEST(Level1Objective, RefusesATargetBeyondTheLongestChain) {
  // 40 links of 18 mm reach 720 mm along the trajectory; a target at 800 mm cannot be reached.
  const std::string m = format_error([] { Level1Objective o(straight_trajectory(800, 2.0), Level1Settings{}); });
  EXPECT_NE(m.find("straight: target: lies 800 mm"), std::string::npos) << m;
  EXPECT_NE(m.find("unreachable"), std::string::npos) << m;
}

TEST(OptimiseTrajectory, FollowsTheAortaBranchesFromTheSource) {
  // Truth: the VMTK centreline's two polylines, source to iliac ends (README: 77.8 and 76.2 mm).
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  const Centreline c = read_centreline(shared_data("aorta-centerline.vtp"), o);
  TrajectoryTarget t0, t1, none;
  t0.branch = 0;
  t1.branch = 1;
  const Trajectory a = make_trajectory(c, t0, "aorta"), b = make_trajectory(c, t1, "aorta");
  EXPECT_NEAR(a.target_arc_mm(), 77.8, 0.05);
  EXPECT_NEAR(b.target_arc_mm(), 76.2, 0.05);
  EXPECT_EQ(a.target_index, a.size() - 1);
  EXPECT_EQ((a.points_mm.front() - b.points_mm.front()).norm(), 0.0);
  // Default: the End farthest from the source.
  EXPECT_EQ(make_trajectory(c, none, "aorta").points_mm, a.points_mm);
  // A target point: the nearest centreline point, on the branch that holds it.
  TrajectoryTarget p;
  p.point_mm = b.points_mm[150] + Eigen::Vector3d(0.5, 0.0, 0.0);
  const Trajectory tp = make_trajectory(c, p, "aorta");
  EXPECT_EQ(tp.points_mm, b.points_mm);
  EXPECT_EQ(tp.target_index, 150);
}

TEST(OptimiseTrajectory, JoinsBranchesThroughBifurcations) {
  // A tree: trunk 0 -> 20 mm along z, then two children. The path to child 1's end is the trunk
  // then child 1, the shared node once.
  const auto trunk = straight_points({0, 0, 0}, {0, 0, 20}, 1.0);
  const auto left = straight_points({0, 0, 20}, {-10, 0, 30}, 1.0);
  const auto right = straight_points({0, 0, 20}, {10, 0, 30}, 1.0);
  const Centreline c = centreline_from({trunk, left, right});
  TrajectoryTarget t;
  t.branch = 2;
  const Trajectory tr = make_trajectory(c, t, "tree");
  ASSERT_EQ(tr.size(), static_cast<int>(trunk.size() + right.size() - 1));
  EXPECT_NEAR((tr.points_mm.back() - Eigen::Vector3d(10, 0, 30)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(tr.target_arc_mm(), 20.0 + std::sqrt(200.0), 1e-9);
}

TEST(OptimiseTrajectory, RefusesEmptyOnePointAndUnreachableTargets) {
  EXPECT_NE(format_error([] { make_trajectory(Centreline{}, TrajectoryTarget{}, "c.vtp"); }).find("c.vtp: branches"),
            std::string::npos);
  Centreline one;
  one.branches.emplace_back();
  one.branches[0].points.emplace_back();
  EXPECT_NE(format_error([&] { make_trajectory(one, TrajectoryTarget{}, "c.vtp"); }).find("c.vtp: branches[0]"),
            std::string::npos);
  EXPECT_NE(format_error([] { make_trajectory(std::vector<Eigen::Vector3d>{{0, 0, 0}}, 0, "p"); }).find("p: points"),
            std::string::npos);
  const Centreline line = centreline_from({straight_points({0, 0, 0}, {0, 0, 50})});
  TrajectoryTarget far;
  far.point_mm = Eigen::Vector3d(30, 0, 25);
  EXPECT_NE(format_error([&] { make_trajectory(line, far, "c.vtp"); }).find("c.vtp: target: point (30, 0, 25) is 30 mm"),
            std::string::npos);
  TrajectoryTarget source;
  source.point_mm = Eigen::Vector3d(0, 0, -1);
  EXPECT_NE(format_error([&] { make_trajectory(line, source, "c.vtp"); }).find("c.vtp: target: the target is the source"),
            std::string::npos);
  TrajectoryTarget branch;
  branch.branch = 3;
  EXPECT_NE(format_error([&] { make_trajectory(line, branch, "c.vtp"); }).find("c.vtp: target_branch: must lie in [0, 0]"),
            std::string::npos);
}
