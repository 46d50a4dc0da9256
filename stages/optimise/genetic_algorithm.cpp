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

constexpr std::size_t kDiversitySample = 1415;  // 10^6 pairs

GenerationRecord summarise(const Objective& objective, const std::vector<Individual>& population, int generation,
                           long evaluations, double wall_time_s) {
  GenerationRecord r;
  r.generation = generation;
  r.best = population.front().evaluation.fitness;
  r.worst = population.back().evaluation.fitness;
  double sum = 0.0;
  for (const Individual& ind : population) sum += ind.evaluation.fitness;
  r.mean = sum / double(population.size());
  // Every pair up to kDiversitySample individuals; beyond, the pairs of an evenly strided sample of
  // the ranked population (every pair of 10^4 individuals took 50 s; the sample's 10^6 pairs
  // take about 1 s, and a population of 40 is measured exactly as before).
  const std::size_t n = population.size();
  const std::size_t m = std::min(n, kDiversitySample);
  double d = 0.0;
  long pairs = 0;
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a + 1; b < m; ++b, ++pairs)
      d += objective.distance(population[a * n / m].genome, population[b * n / m].genome);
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

namespace {

// The run's own threads evaluate every slot.
class LocalEvaluator final : public BatchEvaluator {
 public:
  explicit LocalEvaluator(WorkerPool& pool) : pool_(pool) {}
  int workers() const override { return pool_.size(); }
  void evaluate(EvaluationBatch& batch, const std::function<void(std::size_t, int)>& evaluate_here) override {
    pool_.parallel_for(batch.slots.size(), evaluate_here);
  }

 private:
  WorkerPool& pool_;
};

bool stagnated(const GaSettings& s, const std::vector<GenerationRecord>& history, int g) {
  const int G = s.stagnation_generations;
  if (G <= 0 || g < G) return false;
  const double before = history[static_cast<std::size_t>(g - G)].mean;
  return history.back().mean - before <= s.stagnation_epsilon * std::abs(before);
}

}  // namespace

Evaluation evaluate_unit_slot(const Objective& objective, const Genome& genome, std::uint64_t seed, int generation,
                              std::uint64_t unit_slot, int worker) {
  const auto units = static_cast<std::uint64_t>(objective.units());
  RandomStream rng(seed, static_cast<std::uint64_t>(generation), unit_slot / units, StreamPurpose::Evaluate);
  const EvaluationContext context{&rng, worker};
  return units == 1 ? objective.evaluate(genome, context)
                    : objective.evaluate_unit(genome, static_cast<int>(unit_slot % units), context);
}

GaResult run_genetic_algorithm(Objective& objective, const GaSettings& s, const std::vector<Genome>& initial,
                               const std::function<void(const GenerationRecord&)>& on_generation) {
  GaHooks hooks;
  hooks.on_generation = on_generation;
  return run_genetic_algorithm(objective, s, initial, hooks);
}

GaResult run_genetic_algorithm(Objective& objective, const GaSettings& s, const std::vector<Genome>& initial,
                               const GaHooks& hooks) {
  validate_ga_settings(s);
  const GenomeLayout& layout = objective.layout();
  if (initial.size() > static_cast<std::size_t>(s.population))
    throw std::invalid_argument("initial: " + std::to_string(initial.size()) + " genomes for a population of " +
                                std::to_string(s.population));
  for (std::size_t i = 0; i < initial.size(); ++i)
    validate_genome(layout, initial[i], "initial[" + std::to_string(i) + "]");
  const std::size_t n = static_cast<std::size_t>(s.population);
  if (hooks.resume) {
    const GaState& r = *hooks.resume;
    if (r.population.size() != n)
      throw std::invalid_argument("resume: the state holds " + std::to_string(r.population.size()) +
                                  " individuals, the run's population is " + std::to_string(n));
    if (r.generation < 0 || r.generation > s.generations || r.history.size() != std::size_t(r.generation) + 1)
      throw std::invalid_argument("resume: the state is at generation " + std::to_string(r.generation) +
                                  " of a run of " + std::to_string(s.generations));
    for (std::size_t i = 0; i < n; ++i)
      validate_genome(layout, r.population[i].genome, "resume: population[" + std::to_string(i) + "]");
  }

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const double cpu0 = process_cpu_seconds();
  const auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  WorkerPool pool(hooks.evaluator ? 1 : s.threads);
  LocalEvaluator local(pool);
  BatchEvaluator& evaluator = hooks.evaluator ? *hooks.evaluator : local;
  objective.prepare_workers(evaluator.workers());

  // Evaluates the batch's slots of `individuals` for generation g, whoever evaluates them. An
  // objective of several units is handed over unit by unit (slot * units + unit), each unit a
  // copy of its individual's genome, and each individual's units combined in unit order.
  const std::size_t units = static_cast<std::size_t>(objective.units());
  std::vector<Individual> unit_work;
  const auto evaluate_all = [&](std::vector<Individual>& individuals, int g, std::vector<std::size_t> slots) {
    std::vector<Individual>& work = units == 1 ? individuals : unit_work;
    EvaluationBatch batch{g, &work, {}};
    if (units == 1) {
      batch.slots = slots;
    } else {
      work.resize(individuals.size() * units);
      for (std::size_t slot : slots)
        for (std::size_t u = 0; u < units; ++u) {
          work[slot * units + u].genome = individuals[slot].genome;
          batch.slots.push_back(slot * units + u);
        }
    }
    evaluator.evaluate(batch, [&](std::size_t i, int worker) {
      Individual& ind = work[batch.slots[i]];
      ind.evaluation = evaluate_unit_slot(objective, ind.genome, s.seed, g, batch.slots[i], worker);
    });
    if (units > 1)
      for (std::size_t slot : slots) {
        std::vector<Evaluation> parts;
        for (std::size_t u = 0; u < units; ++u) parts.push_back(std::move(work[slot * units + u].evaluation));
        individuals[slot].evaluation = objective.combine_units(std::move(parts));
      }
    for (std::size_t slot : slots)
      if (!std::isfinite(individuals[slot].evaluation.fitness))
        throw std::runtime_error("objective returned a non-finite fitness for generation " + std::to_string(g) +
                                 " slot " + std::to_string(slot));
  };

  GaState st;
  if (hooks.resume) {
    st = *hooks.resume;
  } else {
    st.population.resize(n);
    pool.parallel_for(n, [&](std::size_t slot, int) {
      if (slot < initial.size()) {
        st.population[slot].genome = initial[slot];
      } else {
        RandomStream rng(s.seed, 0, slot, StreamPurpose::Initialise);
        st.population[slot].genome = random_genome(layout, rng);
      }
    });
    std::vector<std::size_t> all(n);
    std::iota(all.begin(), all.end(), std::size_t{0});
    evaluate_all(st.population, 0, std::move(all));
    st.evaluations = static_cast<long>(n);
    rank(st.population);
    st.best = st.population.front();
    st.history.push_back(summarise(objective, st.population, 0, st.evaluations, seconds()));
    if (hooks.on_generation) hooks.on_generation(st.history.back());
    if (hooks.on_state) hooks.on_state(st);
  }

  const std::size_t elites = static_cast<std::size_t>(s.elite_count);
  std::vector<Individual> next(n);
  std::vector<std::size_t> bred(n - elites);
  std::iota(bred.begin(), bred.end(), elites);
  for (int g = st.generation + 1; g <= s.generations && !st.stopped_on_stagnation; ++g) {
    pool.parallel_for(n, [&](std::size_t slot, int) {
      if (slot < elites) {
        next[slot] = st.population[slot];
        return;
      }
      RandomStream rng(s.seed, static_cast<std::uint64_t>(g), slot, StreamPurpose::Breed);
      const Genome& a = st.population[tournament_select(s.population, s.tournament_size, rng)].genome;
      const Genome& b = st.population[tournament_select(s.population, s.tournament_size, rng)].genome;
      next[slot].genome = rng.bernoulli(s.crossover_rate) ? uniform_crossover(layout, a, b, rng) : a;
      mutate(layout, s.mutation, next[slot].genome, rng);
    });
    evaluate_all(next, g, bred);
    st.evaluations += static_cast<long>(n - elites);
    st.population.swap(next);
    rank(st.population);
    if (st.population.front().evaluation.fitness > st.best.evaluation.fitness) st.best = st.population.front();
    st.history.push_back(summarise(objective, st.population, g, st.evaluations, seconds()));
    st.generation = g;
    st.stopped_on_stagnation = stagnated(s, st.history, g);
    if (hooks.on_generation) hooks.on_generation(st.history.back());
    if (hooks.on_state) hooks.on_state(st);
  }
  GaResult result;
  result.threads = evaluator.threads();
  result.population = std::move(st.population);
  result.best = std::move(st.best);
  result.history = std::move(st.history);
  result.evaluations = st.evaluations;
  result.stopped_on_stagnation = st.stopped_on_stagnation;
  result.wall_time_s = seconds();
  result.cpu_time_s = process_cpu_seconds() - cpu0;
  return result;
}

}  // namespace endoproto
