// The genetic algorithm's parts against their probability laws and invariants: counter-based
// streams, mutation and crossover rates, tournament selection, elitism, stagnation, and the
// identity of runs across thread counts. Statistical checks use 5 standard deviations of the
// binomial law (a false failure about once in 1.7 million runs), with fixed seeds.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "formats/error.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/genome.hpp"
#include "stages/optimise/random_stream.hpp"
#include "stages/optimise/worker_pool.hpp"

using namespace endoproto;

namespace {

GenomeLayout level1_like_layout() {
  GenomeLayout l;
  l.bit_genes = 40;
  l.bits_per_gene = 3;
  l.integers = {{"n_links", 1, 40}};
  l.reals = {{"lever_arm_mm", "mm", 0.5, 1.5}};
  return l;
}

// Binomial tolerance: 5 standard deviations of a frequency estimated from n trials.
double five_sigma(double p, double n) { return 5.0 * std::sqrt(p * (1.0 - p) / n); }

// OneMax on the bits (plus the integer gene / its max): a smooth landscape with a known optimum.
class OneMax : public Objective {
 public:
  explicit OneMax(GenomeLayout l) : layout_(std::move(l)) {}
  const GenomeLayout& layout() const override { return layout_; }
  std::vector<std::string> figure_names() const override { return {"ones"}; }
  Evaluation evaluate(const Genome& g, const EvaluationContext&) const override {
    const double ones = std::accumulate(g.bits.begin(), g.bits.end(), 0.0);
    return {ones + double(g.integers.at(0)) / double(layout_.integers[0].max), {ones}};
  }

 private:
  GenomeLayout layout_;
};

class Constant : public Objective {
 public:
  const GenomeLayout& layout() const override { return layout_; }
  std::vector<std::string> figure_names() const override { return {}; }
  Evaluation evaluate(const Genome&, const EvaluationContext&) const override { return {1.0, {}}; }

 private:
  GenomeLayout layout_ = level1_like_layout();
};

}  // namespace

TEST(GaRandomStream, IsAPureFunctionOfItsKeys) {
  // Truth: the stream is defined by (seed, generation, index, purpose) only.
  RandomStream a(7, 3, 5, StreamPurpose::Breed), b(7, 3, 5, StreamPurpose::Breed);
  RandomStream c(7, 3, 6, StreamPurpose::Breed), d(7, 3, 5, StreamPurpose::Evaluate);
  int same_c = 0, same_d = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    same_c += x == c.next_u64();
    same_d += x == d.next_u64();
  }
  EXPECT_EQ(same_c, 0);
  EXPECT_EQ(same_d, 0);
}

TEST(GaRandomStream, UniformAndIntegerDrawsFollowTheirLaws) {
  // Truth: U(0,1) has mean 1/2 and variance 1/12; uniform_int(0, 9) hits each value with 1/10.
  RandomStream r(1, 0, 0, StreamPurpose::Test);
  const int n = 200000;
  double sum = 0.0;
  std::vector<int> counts(10, 0);
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    const long k = r.uniform_int(0, 9);
    ASSERT_GE(k, 0);
    ASSERT_LE(k, 9);
    ++counts[static_cast<std::size_t>(k)];
  }
  EXPECT_NEAR(sum / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  for (int c : counts) EXPECT_NEAR(double(c) / n, 0.1, five_sigma(0.1, n));
}

TEST(GaMutation, BitFlipRateIsTheSetProbability) {
  const GenomeLayout layout = level1_like_layout();
  MutationRates rates;
  rates.bit_flip = 0.03;
  rates.integer_change = 0.0;
  rates.real_change = 0.0;
  long flips = 0, bits = 0;
  for (int i = 0; i < 3000; ++i) {
    RandomStream init(11, 0, i, StreamPurpose::Initialise), rng(11, 1, i, StreamPurpose::Breed);
    const Genome before = random_genome(layout, init);
    Genome after = before;
    mutate(layout, rates, after, rng);
    for (std::size_t b = 0; b < before.bits.size(); ++b) flips += before.bits[b] != after.bits[b];
    bits += static_cast<long>(before.bits.size());
    EXPECT_EQ(before.integers, after.integers);
    EXPECT_EQ(before.reals, after.reals);
  }
  EXPECT_NEAR(double(flips) / bits, 0.03, five_sigma(0.03, double(bits)));
}

TEST(GaMutation, LinkCountMovesAtItsRateByNonZeroStepsWithinItsRange) {
  GenomeLayout layout = level1_like_layout();
  MutationRates rates;
  rates.bit_flip = 0.0;
  rates.integer_change = 0.2;
  rates.integer_spread = 2;
  rates.real_change = 0.0;
  const int n = 20000;
  int changed = 0, at_bound_changed = 0, at_bound_chosen = 0;
  for (int i = 0; i < n; ++i) {
    RandomStream rng(5, 1, i, StreamPurpose::Breed);
    Genome g = random_genome(layout, rng);
    const long start = (i % 10 == 0) ? 40 : 20;  // every tenth genome sits on the upper bound
    g.integers[0] = start;
    mutate(layout, rates, g, rng);
    const long step = g.integers[0] - start;
    ASSERT_LE(std::abs(step), 2);
    ASSERT_GE(g.integers[0], 1);
    ASSERT_LE(g.integers[0], 40);
    if (start == 40) {
      ++at_bound_chosen;
      at_bound_changed += step != 0;
    }
    changed += step != 0;
  }
  // Truth: a chosen gene always moves (reflected at the bound), so the change rate is the rate.
  EXPECT_NEAR(double(changed) / n, 0.2, five_sigma(0.2, n));
  EXPECT_NEAR(double(at_bound_changed) / at_bound_chosen, 0.2, five_sigma(0.2, at_bound_chosen));
}

TEST(GaMutation, RealGenesMoveAtTheirRateAndStayInRange) {
  const GenomeLayout layout = level1_like_layout();
  MutationRates rates;
  rates.bit_flip = 0.0;
  rates.integer_change = 0.0;
  rates.real_change = 0.1;
  rates.real_sigma_fraction = 0.5;  // large steps: clamping is exercised
  const int n = 20000;
  int changed = 0;
  for (int i = 0; i < n; ++i) {
    RandomStream rng(9, 1, i, StreamPurpose::Breed);
    Genome g = random_genome(layout, rng);
    const double before = g.reals[0];
    mutate(layout, rates, g, rng);
    ASSERT_GE(g.reals[0], 0.5);
    ASSERT_LE(g.reals[0], 1.5);
    changed += g.reals[0] != before;
  }
  EXPECT_NEAR(double(changed) / n, 0.1, five_sigma(0.1, n));
}

TEST(GaCrossover, EachGeneComesWholeFromEitherParentWithProbabilityHalf) {
  const GenomeLayout layout = level1_like_layout();
  Genome a, b;
  a.bits.assign(120, 0);
  b.bits.assign(120, 1);
  a.integers = {1};
  b.integers = {40};
  a.reals = {0.5};
  b.reals = {1.5};
  const int n = 4000;
  std::vector<int> from_b(40, 0);
  int int_from_b = 0, real_from_b = 0;
  for (int i = 0; i < n; ++i) {
    RandomStream rng(3, 1, i, StreamPurpose::Breed);
    const Genome c = uniform_crossover(layout, a, b, rng);
    for (int gene = 0; gene < 40; ++gene) {
      const unsigned v = bit_gene_value(layout, c, gene);
      ASSERT_TRUE(v == 0u || v == 7u) << "gene " << gene << " mixes its parents' bits";
      from_b[static_cast<std::size_t>(gene)] += v == 7u;
    }
    int_from_b += c.integers[0] == 40;
    real_from_b += c.reals[0] == 1.5;
  }
  for (int f : from_b) EXPECT_NEAR(double(f) / n, 0.5, five_sigma(0.5, n));
  EXPECT_NEAR(double(int_from_b) / n, 0.5, five_sigma(0.5, n));
  EXPECT_NEAR(double(real_from_b) / n, 0.5, five_sigma(0.5, n));
}

TEST(GaSelection, TournamentWinnersFollowTheOrderStatisticLaw) {
  // Truth: with t draws with replacement among P ranked candidates, the winner has rank r with
  // probability ((P - r) / P)^t - ((P - r - 1) / P)^t: mostly good ones, some weaker ones.
  const int P = 40, t = 2, n = 200000;
  std::vector<int> counts(P, 0);
  RandomStream rng(2, 0, 0, StreamPurpose::Test);
  for (int i = 0; i < n; ++i) ++counts[static_cast<std::size_t>(tournament_select(P, t, rng))];
  for (int r = 0; r < P; ++r) {
    const double p = std::pow(double(P - r) / P, t) - std::pow(double(P - r - 1) / P, t);
    EXPECT_NEAR(double(counts[static_cast<std::size_t>(r)]) / n, p, five_sigma(p, n) + 1e-12) << "rank " << r;
  }
}

TEST(GeneticAlgorithm, ElitismNeverLosesTheBestAndEvaluationsAreCounted) {
  OneMax objective(level1_like_layout());
  GaSettings s;
  s.population = 30;
  s.generations = 40;
  s.seed = 4;
  s.threads = 2;
  const GaResult r = run_genetic_algorithm(objective, s);
  ASSERT_EQ(r.history.size(), 41u);
  for (std::size_t g = 1; g < r.history.size(); ++g) {
    EXPECT_GE(r.history[g].best, r.history[g - 1].best) << "generation " << g;
    EXPECT_LE(r.history[g].worst, r.history[g].mean);
    EXPECT_LE(r.history[g].mean, r.history[g].best);
    EXPECT_GE(r.history[g].diversity, 0.0);
    EXPECT_LE(r.history[g].diversity, 1.0);
  }
  // Truth: the initial population, then population - elite new candidates per generation.
  EXPECT_EQ(r.evaluations, 30 + 40 * (30 - s.elite_count));
  EXPECT_EQ(r.history.back().evaluations, r.evaluations);
  // OneMax improves under selection: the final best clearly beats the initial best.
  EXPECT_GT(r.history.back().best, r.history.front().best + 10.0);
  EXPECT_DOUBLE_EQ(r.best.evaluation.fitness, r.history.back().best);
}

TEST(GeneticAlgorithm, StopsOnStagnationOfTheMean) {
  // Truth: a constant objective's mean never improves, so the run stops at generation G.
  Constant objective;
  GaSettings s;
  s.population = 10;
  s.generations = 50;
  s.stagnation_generations = 5;
  s.threads = 1;
  const GaResult r = run_genetic_algorithm(objective, s);
  EXPECT_TRUE(r.stopped_on_stagnation);
  EXPECT_EQ(r.history.size(), 6u);
}

TEST(GeneticAlgorithm, RunsAreIdenticalForAnyThreadCount) {
  OneMax objective(level1_like_layout());
  GaSettings s;
  s.population = 24;
  s.generations = 15;
  s.seed = 99;
  std::vector<GaResult> runs;
  for (int threads : {1, 2, 3}) {
    s.threads = threads;
    runs.push_back(run_genetic_algorithm(objective, s));
  }
  for (std::size_t k = 1; k < runs.size(); ++k) {
    ASSERT_EQ(runs[k].history.size(), runs[0].history.size());
    for (std::size_t g = 0; g < runs[0].history.size(); ++g) {
      EXPECT_EQ(runs[k].history[g].best, runs[0].history[g].best);
      EXPECT_EQ(runs[k].history[g].mean, runs[0].history[g].mean);
      EXPECT_EQ(runs[k].history[g].worst, runs[0].history[g].worst);
      EXPECT_EQ(runs[k].history[g].diversity, runs[0].history[g].diversity);
    }
    EXPECT_EQ(runs[k].best.genome, runs[0].best.genome);
    for (std::size_t i = 0; i < runs[0].population.size(); ++i)
      EXPECT_EQ(runs[k].population[i].genome, runs[0].population[i].genome);
  }
}

TEST(GeneticAlgorithm, InitialGenomesEnterTheFirstPopulation) {
  OneMax objective(level1_like_layout());
  Genome all_ones;
  all_ones.bits.assign(120, 1);
  all_ones.integers = {40};
  all_ones.reals = {1.0};
  GaSettings s;
  s.population = 10;
  s.generations = 1;
  const GaResult r = run_genetic_algorithm(objective, s, {all_ones});
  // Truth: the all-ones genome is OneMax's optimum, 120 + 40 / 40.
  EXPECT_DOUBLE_EQ(r.history.front().best, 121.0);
}

TEST(GeneticAlgorithm, RefusesBadSettingsAndGenomesBeforeEvaluating) {
  OneMax objective(level1_like_layout());
  GaSettings s;
  s.population = 0;
  try {
    run_genetic_algorithm(objective, s);
    FAIL() << "population 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("population"), std::string::npos) << e.what();
  }
  s = GaSettings{};
  s.generations = 0;
  EXPECT_THROW(run_genetic_algorithm(objective, s), std::invalid_argument);
  s = GaSettings{};
  s.elite_count = 40;
  EXPECT_THROW(run_genetic_algorithm(objective, s), std::invalid_argument);
  Genome bad;
  bad.bits.assign(120, 0);
  bad.integers = {41};  // out of [1, 40]
  bad.reals = {1.0};
  try {
    run_genetic_algorithm(objective, GaSettings{}, {bad});
    FAIL() << "invalid genome accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("initial[0]: genome.n_links"), std::string::npos) << e.what();
  }
}

TEST(GaWorkerPool, CoversEveryIndexOnceAndRethrows) {
  WorkerPool pool(3);
  EXPECT_EQ(pool.size(), 3);
  for (int round = 0; round < 20; ++round) {
    std::vector<std::atomic<int>> hits(257);
    pool.parallel_for(hits.size(), [&](std::size_t i, int worker) {
      EXPECT_GE(worker, 0);
      EXPECT_LT(worker, 3);
      ++hits[i];
    });
    for (auto& h : hits) ASSERT_EQ(h.load(), 1);
  }
  EXPECT_THROW(pool.parallel_for(10, [](std::size_t i, int) {
    if (i == 7) throw std::runtime_error("seven");
  }),
               std::runtime_error);
  std::atomic<int> after{0};
  pool.parallel_for(5, [&](std::size_t, int) { ++after; });
  EXPECT_EQ(after.load(), 5);
}
