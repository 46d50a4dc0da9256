// The level-1 kinematics and its distance queries against analytic truths: exact distances
// (brute force over every segment), a straight duct that every chain follows exactly, a kinked
// duct whose gap integral has a closed form, rigid links and alternating pin joints within their
// limits, and shorter links following a helix more closely.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "formats/centreline_io/centreline_io.hpp"
#include "stages/optimise/polyline_distance.hpp"
#include "stages/optimise/trajectory_follower.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::testing;

namespace {

Trajectory aorta_branch(int branch) {
  CentrelineReadOptions o;
  o.file_frame = Frame::RAS;
  TrajectoryTarget t;
  t.branch = branch;
  return make_trajectory(read_centreline(shared_data("aorta-centerline.vtp"), o), t, "aorta");
}

}  // namespace

TEST(PolylineDistance, EqualsBruteForceNearAndFar) {
  // Truth: the minimum over every segment. Points from 0 to ~60 mm off the curve exercise the fine
  // grid, both coarse grids and the kd-tree; tolerance 1e-9 mm (rounding only).
  for (const Trajectory& t : {aorta_branch(0), helix_trajectory(25, 80, 0.75, 10)}) {
    const PolylineDistance d(t.points_mm);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (double spread : {0.2, 1.0, 3.0, 8.0, 30.0, 60.0}) {
      for (int i = 0; i < 2000; ++i) {
        const Eigen::Vector3d base = t.points_mm[rng() % t.points_mm.size()];
        const Eigen::Vector3d p = base + spread * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
        ASSERT_NEAR(d.distance(p), d.distance_brute_force(p), 1e-9) << t.where << " spread " << spread;
      }
    }
    for (const Eigen::Vector3d& v : t.points_mm) ASSERT_NEAR(d.distance(v), 0.0, 1e-12);
  }
}

TEST(PolylineDistance, HandlesASinglePointAndNonFiniteQueries) {
  const PolylineDistance d({Eigen::Vector3d(1, 2, 3)});
  EXPECT_NEAR(d.distance({4, 6, 3}), 5.0, 1e-12);    // 3-4-5 triangle
  EXPECT_NEAR(d.distance({1, 2, 103}), 100.0, 1e-9);  // far: kd-tree path
  EXPECT_TRUE(std::isnan(d.distance({NAN, 0, 0})));
}

TEST(TrajectoryFollower, EveryChainFollowsAStraightDuctExactly) {
  // Truth: on a straight duct aligned with the entry, every joint angle is 0 and every point of
  // the chain lies on the line, so dist = 0 and the head reaches the end if the chain is long
  // enough. Tolerance 1e-9 mm.
  const Trajectory t = straight_trajectory(100.0);
  const TrajectoryFollower f(t, 720.0);
  const FollowSettings s;
  for (const std::vector<double>& lengths :
       {std::vector<double>(30, 4.0), std::vector<double>(8, 18.0), std::vector<double>{6, 18, 4, 10, 12, 8, 16, 14, 12}}) {
    const FollowResult r = f.follow(lengths, s);
    EXPECT_NEAR(r.dist, 0.0, 1e-9);
    EXPECT_NEAR(r.max_gap_mm, 0.0, 1e-9);
    EXPECT_TRUE(r.reached_target);
    EXPECT_EQ(r.reached_index, t.target_index);
    // Placements every 1/100 of the target's arc: the head reaches it at the 100th.
    EXPECT_EQ(r.steps, 100);
    EXPECT_NEAR(r.insertion_mm, 100.0, 1e-9);
    const ChainPose pose = f.pose(lengths, 60.0, s);
    for (double a : pose.angles_rad) EXPECT_NEAR(a, 0.0, 1e-12);
  }
  // A 50 mm chain stops fully inserted with its head at arc 50: point index 100 (0.5 mm spacing).
  const FollowResult r = f.follow(std::vector<double>(5, 10.0), s);
  EXPECT_FALSE(r.reached_target);
  EXPECT_EQ(r.reached_index, 100);
  EXPECT_NEAR(r.insertion_mm, 50.0, 1e-9);
}

TEST(TrajectoryFollower, GapIntegralOfAStiffChainPastAKinkHasItsClosedForm) {
  // Duct: 20 mm along z, then 30 mm along x (a 90 degree kink). With a joint limit of 1e-9
  // degrees the chain stays straight along z, so at depth d its farthest point, the head, is
  // d - 20 mm from the duct (the kink is the nearest duct point), and the head never gets past
  // the kink. Placements every 0.5 mm (50 mm / 100), progression steps of 5 mm:
  //   dist = sum_{k=41..120} (0.5 k - 20) * 0.5 / 5 = 0.05 * (1 + ... + 80) = 162.
  auto pts = straight_points({0, 0, 0}, {0, 0, 20});
  const auto leg = straight_points({0, 0, 20}, {30, 0, 20});
  pts.insert(pts.end(), leg.begin() + 1, leg.end());
  const int kink = 40, last = static_cast<int>(pts.size()) - 1;
  const TrajectoryFollower f(make_trajectory(pts, last, "kink"), 720.0);
  FollowSettings s;
  s.joint_limit_deg = 1e-9;
  const FollowResult r = f.follow(std::vector<double>(6, 10.0), s);
  EXPECT_NEAR(r.dist, 162.0, 1e-6);
  EXPECT_NEAR(r.max_gap_mm, 40.0, 1e-6);
  EXPECT_EQ(r.reached_index, kink);
  EXPECT_EQ(r.steps, 120);
}

TEST(TrajectoryFollower, LinksAreRigidAndJointsAlternateWithinTheirLimits) {
  // Truth: the chain's kinematics. Link j spans exactly L_j; link j's frame is link j-1's turned
  // about x (odd joints, 1-based) or y (even joints) by the joint angle, which stays within the
  // limit. Tolerance 1e-9 (rounding over 20 rotations).
  const Trajectory t = helix_trajectory(12, 20, 2, 10);  // tight: joints hit their limits
  const TrajectoryFollower f(t, 720.0);
  FollowSettings s;
  s.joint_limit_deg = 25.0;
  const std::vector<double> lengths = {8, 4, 6, 10, 4, 4, 12, 6, 8, 4, 6, 4, 14, 4, 6, 8, 4, 4, 6, 10};
  int at_limit = 0;
  for (double depth : {5.0, 40.0, 90.0, 130.0}) {
    const ChainPose p = f.pose(lengths, depth, s);
    Eigen::Matrix3d previous = f.base_frame();
    for (std::size_t j = 0; j < lengths.size(); ++j) {
      EXPECT_NEAR((p.joints_mm[j + 1] - p.joints_mm[j]).norm(), lengths[j], 1e-9);
      EXPECT_NEAR((p.joints_mm[j + 1] - p.joints_mm[j] - lengths[j] * p.frames[j].col(2)).norm(), 0.0, 1e-9);
      const double a = p.angles_rad[j];
      EXPECT_LE(std::abs(a), 25.0 * std::numbers::pi / 180.0 + 1e-12);
      at_limit += std::abs(std::abs(a) - 25.0 * std::numbers::pi / 180.0) < 1e-9;
      const Eigen::Vector3d axis = (j % 2 == 0) ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      const Eigen::Matrix3d expected = previous * Eigen::AngleAxisd(a, axis).toRotationMatrix();
      EXPECT_LT((p.frames[j] - expected).norm(), 1e-9) << "depth " << depth << " link " << j;
      EXPECT_LT((p.frames[j].transpose() * p.frames[j] - Eigen::Matrix3d::Identity()).norm(), 1e-9);
      previous = p.frames[j];
    }
  }
  EXPECT_GT(at_limit, 0) << "the tight helix should drive some joint to its limit";
}

TEST(TrajectoryFollower, LinksNotYetInsertedLieOnTheEntryLine) {
  // Truth: at depth d the chain's base is at source + (d - L) t0; links behind the source are
  // straight along t0.
  const Trajectory t = s_curve_trajectory(30, 20);
  const TrajectoryFollower f(t, 720.0);
  const std::vector<double> lengths = {10, 6, 8, 4};
  const Eigen::Vector3d t0 = (t.points_mm[1] - t.points_mm[0]).normalized();
  const ChainPose p = f.pose(lengths, 0.0, FollowSettings{});
  double u = -28.0;
  for (std::size_t j = 0; j <= lengths.size(); ++j) {
    EXPECT_NEAR((p.joints_mm[j] - (t.points_mm[0] + u * t0)).norm(), 0.0, 1e-9);
    if (j < lengths.size()) u += lengths[j];
  }
  EXPECT_NEAR((f.base_frame().col(2) - t0).norm(), 0.0, 1e-12);
}

TEST(TrajectoryFollower, ShorterLinksFollowAHelixMoreClosely) {
  // Truth (geometry): a straight link of length L across a bend of radius rho departs from it by
  // about L^2 / (8 rho), and longer links need larger joint angles; so both the largest gap and
  // the gap sum grow with the link length. Helix of radius 25 mm, pitch 80 mm (curvature radius
  // 31.5 mm).
  const Trajectory t = helix_trajectory(25, 80, 0.75, 10);
  const TrajectoryFollower f(t, 720.0);
  double previous_dist = -1.0, previous_max = -1.0;
  for (double L : {4.0, 6.0, 8.0, 12.0}) {
    const int n = static_cast<int>(std::ceil(t.target_arc_mm() / L)) + 2;
    const FollowResult r = f.follow(std::vector<double>(static_cast<std::size_t>(n), L), FollowSettings{});
    EXPECT_GT(r.dist, previous_dist) << L;
    EXPECT_GT(r.max_gap_mm, previous_max) << L;
    // The chord-versus-arc sagitta bounds the closest follow from below at every length.
    EXPECT_GE(r.max_gap_mm, L * L / (8.0 * 31.5) * 0.5) << L;
    previous_dist = r.dist;
    previous_max = r.max_gap_mm;
  }
}

TEST(TrajectoryFollower, TheOptimisersShortcutGivesTheSameDistAndMax) {
  // Truth: the full computation. Skipping a joint whose bound cannot raise a placement's max
  // leaves dist and max_gap_mm the same up to rounding (a bound and a distance of ~1e-15 mm may
  // round either way): tolerance 1e-9 mm.
  for (const Trajectory& t : {aorta_branch(0), helix_trajectory(25, 80, 0.75, 10), s_curve_trajectory(30, 20)}) {
    const TrajectoryFollower f(t, 720.0);
    std::mt19937 rng(8);
    for (int i = 0; i < 40; ++i) {
      std::vector<double> lengths(1 + rng() % 40);
      for (double& l : lengths) l = 4.0 + 2.0 * double(rng() % 8);
      const FollowResult fast = f.follow(lengths, FollowSettings{}, false), full = f.follow(lengths, FollowSettings{});
      EXPECT_NEAR(fast.dist, full.dist, 1e-9) << t.where << " design " << i;
      EXPECT_NEAR(fast.max_gap_mm, full.max_gap_mm, 1e-9) << t.where << " design " << i;
      EXPECT_EQ(fast.reached_index, full.reached_index);
      EXPECT_TRUE(std::isnan(fast.mean_gap_mm));
      EXPECT_LE(full.mean_gap_mm, full.max_gap_mm);
    }
  }
}
