// The mechanical levels' evaluation, on ducts built analytically around known trajectories:
// in a straight tube the follow controller has nothing to correct (zero distance, no contact,
// no heating, the target reached), the cost is the documented weighted sum of the figures, the
// step experiment's figures are the simulate library's, and an evaluation is deterministic.
// A short level-2 and level-3 run cannot end worse than the reference, which starts in the
// population (elitism).
#include <gtest/gtest.h>

#include <cstdio>

#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/mechanical_objective.hpp"
#include "stages/optimise/mechanical_population.hpp"
#include "stages/optimise/phantom_trajectories.hpp"
#include "stages/simulate/model_from_design.hpp"
#include "stages/simulate/step_response.hpp"
#include "tests/stages/optimise/mechanical_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::testing;

namespace {

ChainDesign design(std::vector<double> lengths, double speed_mm_s) {
  ChainDesign d;
  d.links.lengths_mm = std::move(lengths);
  d.base.insertion_speed_mm_per_s = speed_mm_s;
  return d;
}

// Settings of a short test run: a 1 s step experiment.
MechanicalSettings quick(int level) {
  MechanicalSettings s = default_mechanical_settings(level);
  s.step_duration_s = 1.0;
  return s;
}

}  // namespace

TEST(MechanicalObjective, InAStraightTubeTheChainFollowsExactlyWithoutContactOrHeat) {
  // Truth: along a straight trajectory every follow order is 0 (the path lies on the entry
  // axis), so the chain stays straight on the centreline of a 3 mm tube (clearance 1.5 mm):
  // no contact, no heating (1e-9 J), the head at the target, and a distance to the trajectory
  // of 0 but for the tip's passing the trajectory's end by the last step's insertion (speed x
  // dt; rounding 1e-9 mm).
  const Trajectory t = straight_trajectory(40.0);
  const DistanceGrid grid = tube_grid(t.points_mm, 3.0);
  const MechanicalTask task(t, &grid, "tube");
  const ChainDesign d = design({8, 8, 8}, 20.0);
  const LengthsTable table = distinct_lengths({d.links.lengths_mm}, "test");
  for (int level : {2, 3}) {
    const MechanicalObjective o(d, table, task, quick(level));
    const MechanicalFigures f = o.evaluate_design(d);
    EXPECT_EQ(f.diverged, 0.0) << f.divergence;
    EXPECT_EQ(f.reached_target, 1.0) << level;
    EXPECT_EQ(f.reached_index, t.target_index) << level;
    EXPECT_NEAR(f.reach_fraction, 1.0, 1e-12) << level;
    EXPECT_GE(f.reached_depth_mm, t.target_arc_mm()) << level;
    EXPECT_LE(f.max_distance_mm, d.base.insertion_speed_mm_per_s * f.dt_s + 1e-9) << level;
    EXPECT_LT(f.sma_energy_J, 1e-9) << level;
    EXPECT_EQ(f.max_contact_force_N, 0.0) << level;
    if (level == 3) {
      EXPECT_NEAR(f.cost, 0.0, 1e-9);  // reached, no force, no energy
      EXPECT_EQ(f.dt_s, 5e-4);  // the documented level-3 step: the implicit integrator's
    }
  }
}

TEST(MechanicalObjective, Level2CostIsTheWeightedSumOfTheStepAndFollowFigures) {
  // Truth: the step figures are run_step_order's on the same model (maxima over the joints, a
  // joint out of the band at the end counting the whole duration), and the cost is
  // sum(weight * value / scale) as documented.
  const Trajectory t = s_curve_trajectory(15, 8);
  const MechanicalTask task(t, nullptr, "");
  const ChainDesign d = design({8, 6, 6, 6, 6}, 25.0);
  const MechanicalSettings s = quick(2);
  const MechanicalObjective o(d, distinct_lengths({d.links.lengths_mm}, "test"), task, s);
  const MechanicalFigures f = o.evaluate_design(d);
  ASSERT_EQ(f.diverged, 0.0) << f.divergence;

  const sim::SimulationModel model = sim::model_from_design(d);
  sim::StepOrderOptions so;
  so.order_deg = s.step_order_deg;
  so.duration_s = s.step_duration_s;
  so.integrator = s.duct.integrator;
  so.dt_s = sim::stable_time_step(model, false, so.integrator);
  const sim::StepOrderResult step = sim::run_step_order(model, so);
  double response = 0, overshoot = 0;
  for (std::size_t j = 0; j < step.response_time_s.size(); ++j) {
    response = std::max(response, std::isfinite(step.response_time_s[j]) ? step.response_time_s[j] : so.duration_s);
    overshoot = std::max(overshoot, step.overshoot_deg[j]);
  }
  EXPECT_EQ(f.step_response_time_s, response);
  EXPECT_EQ(f.step_overshoot_deg, overshoot);
  EXPECT_EQ(f.step_energy_J, step.sma_energy_J);

  const MechanicalWeights& w = s.weights;
  EXPECT_DOUBLE_EQ(f.term_tracking, w.tracking.weight * f.rms_distance_mm / w.tracking.scale);
  EXPECT_DOUBLE_EQ(f.term_response, w.response.weight * response / w.response.scale);
  EXPECT_DOUBLE_EQ(f.term_overshoot, w.overshoot.weight * overshoot / w.overshoot.scale);
  EXPECT_DOUBLE_EQ(f.term_energy, w.energy2.weight * (step.sma_energy_J + f.sma_energy_J) / w.energy2.scale);
  EXPECT_DOUBLE_EQ(f.cost, f.term_tracking + f.term_response + f.term_overshoot + f.term_energy);
  EXPECT_LE(f.mean_distance_mm, f.rms_distance_mm);
  EXPECT_LE(f.rms_distance_mm, f.max_distance_mm);
  EXPECT_GT(f.sma_energy_J, 0.0);  // the S-curve needs bending
  EXPECT_EQ(f.max_contact_force_N, 0.0);  // level 2 has no contact

  // Deterministic: a second evaluation gives the same figures (its wall time aside).
  MechanicalFigures again = o.evaluate_design(d);
  again.eval_wall_time_s = f.eval_wall_time_s;
  const std::vector<double> a = again.pack(), b = f.pack();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_TRUE(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i]))) << MechanicalFigures::names()[i];
}

TEST(MechanicalObjective, ShortRunsOnAPhantomNeverEndWorseThanTheReference) {
  // Truth: the reference genome starts in the population and the best individual is kept
  // (elitism), so best cost <= reference cost; printed: by how much the GA improved on it.
  const Trajectory t = s_curve_trajectory(15, 8);
  const DistanceGrid grid = tube_grid(t.points_mm, 3.0);
  const MechanicalTask task(t, &grid, "tube");
  OptimiseInit init;
  init.path = "design.json";
  init.base_design = design({8, 6, 6, 6, 6, 6, 6, 6, 8}, 25.0);
  init.design_lengths_mm = init.base_design.links.lengths_mm;
  for (int level : {2, 3}) {
    GaSettings ga;
    ga.population = 4;
    ga.generations = 2;
    ga.seed = 7;
    ga.threads = 2;
    const MechanicalStart st = mechanical_start(init, level, t, ga.population, ga.seed);
    MechanicalObjective o(st.base, st.table, task, quick(level));
    const MechanicalFigures ref = o.evaluate_design(o.decode(st.reference));
    const GaResult r = run_genetic_algorithm(o, ga, st.initial);
    const MechanicalFigures best = MechanicalFigures::unpack(r.best.evaluation.figures);
    std::printf("level %d on the S-curve phantom: reference cost %.4f, best %.4f (%.1f %% lower), %ld evaluations\n",
                level, ref.cost, best.cost, 100.0 * (1.0 - best.cost / ref.cost), r.evaluations);
    EXPECT_LE(best.cost, ref.cost) << level;
    EXPECT_EQ(r.evaluations, 4 + 2 * (4 - ga.elite_count));
  }
}
