// The paper's level-1 experiment (population 40, 80 generations, lengths 4-18 mm on 3 bits,
// variable link count) on the real aorta centreline and on 3D phantom curves. The paper's result
// is the truth the outcome is held to: the best design reaches the target, keeps its maximum
// link-to-trajectory distance within 5 mm, and is not the trivial design of shortest links.
// Also: a seed gives the same run whatever the thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "formats/centreline_io/centreline_io.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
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

void expect_paper_result(const Trajectory& trajectory, std::uint64_t seed) {
  Level1Objective objective(trajectory, Level1Settings{});
  GaSettings s;  // population 40, 80 generations: the paper's
  s.seed = seed;
  s.threads = 2;
  const GaResult r = run_genetic_algorithm(objective, s);
  const Level1Figures best = objective.figures(r.best.genome, r.best.evaluation);
  std::printf("%s seed %llu: f %.2f, %d links, %.0f mm, reached %d/%d, max %.2f mm, mean %.2f mm\n",
              trajectory.where.c_str(), static_cast<unsigned long long>(seed), best.f, best.n_links,
              best.total_length_mm, best.reached_index, best.target_index, best.max_distance_mm,
              best.mean_distance_mm);
  EXPECT_EQ(best.reached_index, best.target_index) << trajectory.where;
  EXPECT_LE(best.max_distance_mm, 5.0) << trajectory.where;
  const bool all_shortest = std::all_of(best.link_lengths_mm.begin(), best.link_lengths_mm.end(),
                                        [](double l) { return l == 4.0; });
  EXPECT_FALSE(all_shortest) << trajectory.where;
  EXPECT_EQ(r.evaluations, 40 + 80 * (40 - s.elite_count));
}

}  // namespace

TEST(Level1Experiment, AortaLeftIliacBranch) { expect_paper_result(aorta_branch(0), 1); }
TEST(Level1Experiment, AortaRightIliacBranch) { expect_paper_result(aorta_branch(1), 2); }
TEST(Level1Experiment, PhantomSCurveIn3D) { expect_paper_result(s_curve_trajectory(30, 20), 1); }
TEST(Level1Experiment, PhantomHelix) { expect_paper_result(helix_trajectory(25, 80, 0.75, 10), 1); }

TEST(Level1Experiment, SameSeedSameRunWithOneOrTwoThreads) {
  Level1Objective objective(aorta_branch(0), Level1Settings{});
  GaSettings s;
  s.generations = 30;
  s.seed = 12345;
  s.threads = 1;
  const GaResult one = run_genetic_algorithm(objective, s);
  s.threads = 2;
  const GaResult two = run_genetic_algorithm(objective, s);
  ASSERT_EQ(one.history.size(), two.history.size());
  for (std::size_t g = 0; g < one.history.size(); ++g) {
    EXPECT_EQ(one.history[g].best, two.history[g].best) << g;
    EXPECT_EQ(one.history[g].mean, two.history[g].mean) << g;
    EXPECT_EQ(one.history[g].worst, two.history[g].worst) << g;
    EXPECT_EQ(one.history[g].diversity, two.history[g].diversity) << g;
    EXPECT_EQ(one.history[g].evaluations, two.history[g].evaluations) << g;
  }
  EXPECT_EQ(one.best.genome, two.best.genome);
  EXPECT_EQ(one.best.evaluation.fitness, two.best.evaluation.fitness);
}
