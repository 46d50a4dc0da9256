#include "stages/optimise/genetic_algorithm.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <time.h>

#include "stages/optimise/worker_pool.hpp"

namespace endoproto {

namespace {

// CPU time of the process (all threads): on a shared machine, wall time alone hides how much
// work a run took.
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument(field + ": " + what);
}

// Sorts best first; ties keep slot order, so the ranking is a function of the fitness values only.
void rank(std::vector<Individual>& population) {
  std::stable_sort(population.begin(), population.end(), [](const Individual& a, const Individual& b) {
    return a.evaluation.fitness > b.evaluation.fitness;
  });
}

GenerationRecord summarise(const Objective& objective, const std::vector<Individual>& population, int generation,
                           long evaluations, double wall_time_s) {
  GenerationRecord r;
  r.generation = generation;
  r.best = population.front().evaluation.fitness;
  r.worst = population.back().evaluation.fitness;
  double sum = 0.0;
  for (const Individual& ind : population) sum += ind.evaluation.fitness;
  r.mean = sum / double(population.size());
  double d = 0.0;
  long pairs = 0;
  for (std::size_t a = 0; a < population.size(); ++a)
    for (std::size_t b = a + 1; b < population.size(); ++b, ++pairs)
      d += objective.distance(population[a].genome, population[b].genome);
  r.diversity = pairs > 0 ? d / double(pairs) : 0.0;
  r.evaluations = evaluations;
  r.wall_time_s = wall_time_s;
  return r;
}

}  // namespace

void validate_ga_settings(const GaSettings& s) {
  require(s.population >= 2, "population", "must be at least 2 (got " + std::to_string(s.population) + ")");
  require(s.generations >= 1, "generations", "must be at least 1 (got " + std::to_string(s.generations) + ")");
  require(s.tournament_size >= 1, "tournament_size",
          "must be at least 1 (got " + std::to_string(s.tournament_size) + ")");
  require(s.elite_count >= 0 && s.elite_count < s.population, "elite_count",
          "must lie in [0, population) (got " + std::to_string(s.elite_count) + ")");
  const auto probability = [](double p) { return std::isfinite(p) && p >= 0.0 && p <= 1.0; };
  require(probability(s.crossover_rate), "crossover_rate", "must lie in [0, 1]");
  require(probability(s.mutation.bit_flip), "mutation.bit_flip", "must lie in [0, 1]");
  require(probability(s.mutation.integer_change), "mutation.integer_change", "must lie in [0, 1]");
  require(probability(s.mutation.real_change), "mutation.real_change", "must lie in [0, 1]");
  require(s.mutation.integer_spread >= 1, "mutation.integer_spread", "must be at least 1");
  require(std::isfinite(s.mutation.real_sigma_fraction) && s.mutation.real_sigma_fraction >= 0.0,
          "mutation.real_sigma_fraction", "must be finite and >= 0");
  require(s.stagnation_generations >= 0, "stagnation_generations", "must be >= 0");
  require(std::isfinite(s.stagnation_epsilon) && s.stagnation_epsilon >= 0.0, "stagnation_epsilon",
          "must be finite and >= 0");
}

int tournament_select(int population_size, int tournament_size, RandomStream& rng) {
  long winner = population_size - 1;
  for (int k = 0; k < tournament_size; ++k) winner = std::min(winner, rng.uniform_int(0, population_size - 1));
  return static_cast<int>(winner);
}

GaResult run_genetic_algorithm(Objective& objective, const GaSettings& s, const std::vector<Genome>& initial,
                               const std::function<void(const GenerationRecord&)>& on_generation) {
  validate_ga_settings(s);
  const GenomeLayout& layout = objective.layout();
  if (initial.size() > static_cast<std::size_t>(s.population))
    throw std::invalid_argument("initial: " + std::to_string(initial.size()) + " genomes for a population of " +
                                std::to_string(s.population));
  for (std::size_t i = 0; i < initial.size(); ++i)
    validate_genome(layout, initial[i], "initial[" + std::to_string(i) + "]");

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const double cpu0 = process_cpu_seconds();
  const auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  WorkerPool pool(s.threads);
  objective.prepare_workers(pool.size());
  const std::size_t n = static_cast<std::size_t>(s.population);

  const auto evaluate = [&](Individual& ind, int generation, std::size_t slot, int worker) {
    RandomStream rng(s.seed, static_cast<std::uint64_t>(generation), slot, StreamPurpose::Evaluate);
    ind.evaluation = objective.evaluate(ind.genome, EvaluationContext{&rng, worker});
    if (!std::isfinite(ind.evaluation.fitness))
      throw std::runtime_error("objective returned a non-finite fitness for generation " +
                               std::to_string(generation) + " slot " + std::to_string(slot));
  };

  std::vector<Individual> population(n);
  pool.parallel_for(n, [&](std::size_t slot, int worker) {
    if (slot < initial.size()) {
      population[slot].genome = initial[slot];
    } else {
      RandomStream rng(s.seed, 0, slot, StreamPurpose::Initialise);
      population[slot].genome = random_genome(layout, rng);
    }
    evaluate(population[slot], 0, slot, worker);
  });
  long evaluations = static_cast<long>(n);
  rank(population);

  GaResult result;
  result.threads = pool.size();
  result.best = population.front();
  result.history.push_back(summarise(objective, population, 0, evaluations, seconds()));
  if (on_generation) on_generation(result.history.back());

  const std::size_t elites = static_cast<std::size_t>(s.elite_count);
  std::vector<Individual> next(n);
  for (int g = 1; g <= s.generations; ++g) {
    pool.parallel_for(n, [&](std::size_t slot, int worker) {
      if (slot < elites) {
        next[slot] = population[slot];
        return;
      }
      RandomStream rng(s.seed, static_cast<std::uint64_t>(g), slot, StreamPurpose::Breed);
      const Genome& a = population[tournament_select(s.population, s.tournament_size, rng)].genome;
      const Genome& b = population[tournament_select(s.population, s.tournament_size, rng)].genome;
      next[slot].genome = rng.bernoulli(s.crossover_rate) ? uniform_crossover(layout, a, b, rng) : a;
      mutate(layout, s.mutation, next[slot].genome, rng);
      evaluate(next[slot], g, slot, worker);
    });
    evaluations += static_cast<long>(n - elites);
    population.swap(next);
    rank(population);
    if (population.front().evaluation.fitness > result.best.evaluation.fitness) result.best = population.front();
    result.history.push_back(summarise(objective, population, g, evaluations, seconds()));
    if (on_generation) on_generation(result.history.back());

    const int G = s.stagnation_generations;
    if (G > 0 && g >= G) {
      const double before = result.history[static_cast<std::size_t>(g - G)].mean;
      if (result.history.back().mean - before <= s.stagnation_epsilon * std::abs(before)) {
        result.stopped_on_stagnation = true;
        break;
      }
    }
  }
  result.population = std::move(population);
  result.evaluations = evaluations;
  result.wall_time_s = seconds();
  result.cpu_time_s = process_cpu_seconds() - cpu0;
  return result;
}

}  // namespace endoproto
