// The level-1 follower's entry on centrelines whose source lies off the duct's axis, as our own
// centreline stage makes them (its line starts at the given source and hooks onto the medial
// axis within a radius). Truth: the duct's own axis (a straight tube along z), the lumen radius
// the chain must stay within, and formats' branch_start_axis, which the simulator enters along.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "stages/centreline/extract_centreline.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/trajectory_follower.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::testing;

namespace {

constexpr double kRadius = 4.0;  // the tube's lumen radius, mm

// Largest distance from the z axis of the chain's joints past the entry plane z = z0, over
// placements every 1 mm of insertion up to the chain's length.
double widest_joint_off_axis(const TrajectoryFollower& f, const std::vector<double>& lengths, double z0) {
  double total = 0.0, widest = 0.0;
  for (double l : lengths) total += l;
  for (double d = 1.0; d <= total; d += 1.0) {
    const ChainPose p = f.pose(lengths, d, FollowSettings{});
    for (const Eigen::Vector3d& j : p.joints_mm)
      if (j.z() > z0) widest = std::max(widest, j.head<2>().norm());
  }
  return widest;
}

}  // namespace

TEST(FollowerEntry, AHookedCentrelineIsEnteredAlongTheDuctsAxis) {
  // A straight duct of radius 5 mm along +z whose centreline starts 1 mm off the axis and turns
  // onto it within 0.3 mm of z (its first segment 80 degrees from the axis, as the aorta sample's
  // hook), then runs straight to 50 mm. The chain must enter along the axis (within 5 degrees:
  // the 10 mm fit of branch_start_axis takes in the hook) and never leave the lumen: every joint
  // within the radius of the axis. Entering along the first segment put them 30.9 mm off it, the
  // head never reaching the target.
  std::vector<Eigen::Vector3d> pts = {{1.0, 0, 0}, {0.5, 0, 0.1}, {0, 0, 0.3}};
  for (double z = 0.8; z <= 50.0; z += 0.5) pts.emplace_back(0, 0, z);
  Centreline c = centreline_from({pts});
  for (CentrelinePoint& p : c.branches.front().points) p.radius_mm = 5.0;
  const Trajectory t = make_trajectory(c, TrajectoryTarget{}, "hook");
  ASSERT_GT(t.entry_axis.norm(), 0.5);
  const TrajectoryFollower f(t, 200.0);
  const double angle = std::acos(std::clamp(f.base_frame().col(2).dot(Eigen::Vector3d::UnitZ()), -1.0, 1.0));
  EXPECT_LT(angle * 180.0 / M_PI, 5.0);
  for (const std::vector<double>& lengths : {std::vector<double>(6, 10.0), std::vector<double>(10, 6.0)}) {
    EXPECT_LT(widest_joint_off_axis(f, lengths, 0.0), 5.0);
    const FollowResult r = f.follow(lengths, FollowSettings{});
    EXPECT_TRUE(r.reached_target);
    EXPECT_LT(r.max_gap_mm, 5.0);
  }
}

TEST(FollowerEntry, LevelOneOnOurOwnCentrelineOfAnOffAxisSource) {
  // Our centreline stage on a tube's exact distance grid (radius 4 mm along z, 0.5 mm voxels), the
  // source 1 mm off the axis: its line hooks onto the axis. Level 1 on it (population 16, 12
  // generations) must find a design that reaches the target with its links within the lumen
  // (max distance to the trajectory below the radius), and the chain it places must keep every
  // joint within the lumen. Entering along the hook's first segment (87 degrees off the axis),
  // the joints went 72 mm off the axis and the best design stopped halfway, 21 mm off the path.
  GridSpec spec;
  spec.size = {24, 24, 180};
  const Tube tube = make_tube([](double s) { return Eigen::Vector3d(0, 0, s); }, [](double) { return kRadius; },
                              -50.0, 50.0);
  const DistanceGrid grid = make_grid(spec, {tube});
  CentrelineOptions co;
  co.source_mm = Eigen::Vector3d(1.0, 0.0, -40.0);
  co.targets_mm = {Eigen::Vector3d(0.0, 0.0, 40.0)};
  co.threads = 1;
  const CentrelineResult cl = extract_centreline(grid, co);
  const Trajectory t = make_trajectory(cl.centreline, TrajectoryTarget{}, "tube");
  ASSERT_GT(t.arc_mm.back(), 75.0);
  const Eigen::Vector3d first = (t.points_mm[1] - t.points_mm[0]).normalized();
  std::printf("our centreline: first segment %.1f deg off the axis, entry axis %.1f deg\n",
              std::acos(std::abs(first.z())) * 180.0 / M_PI, std::acos(std::abs(t.entry_axis.z())) * 180.0 / M_PI);

  Level1Objective objective(t, Level1Settings{});
  EXPECT_LT(widest_joint_off_axis(objective.follower(), std::vector<double>(6, 12.0), -40.0), kRadius);
  GaSettings s;
  s.population = 16;
  s.generations = 12;
  s.threads = 1;
  const GaResult r = run_genetic_algorithm(objective, s);
  const Level1Figures best = objective.figures(r.best.genome, r.best.evaluation);
  std::printf("level 1 on our centreline: %d links, reached %d/%d, max distance %.2f mm\n", best.n_links,
              best.reached_index, best.target_index, best.max_distance_mm);
  EXPECT_EQ(best.reached_index, best.target_index);
  EXPECT_LT(best.max_distance_mm, kRadius);
}
