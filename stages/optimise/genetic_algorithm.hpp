// The genetic algorithm, as the paper lists its steps (Dumont, Kuhl, Bidaud, ISR 2002, 2.3.4):
// initialisation once; evaluation of every candidate; a partially random selection that keeps
// mostly good candidates and some weaker ones; crossover making a new population that replaces
// the old; a non-deterministic mutation; the new population starts the next step. It stops after
// a number of generations, or earlier when the population's mean quality stagnates.
//
// Choices, and why:
//  - Selection: tournaments of `tournament_size` drawn with replacement. With 3 (the default)
//    the best of three random candidates becomes a parent: the best is picked most often, yet
//    any candidate but the two worst can win against weaker ones (the median one of 40 about
//    half as often as a uniform draw would pick it), which is the paper's "partially
//    unpredictable" selection. Measured over 30 seeds (scripts/bench-optimise), 3 beats 2 on the
//    helix phantom (median f 531.1 against 524.1) and on the aorta (385.5 against 384.9).
//  - Crossover: uniform on genes (genome.hpp), with probability `crossover_rate`; otherwise the
//    child is a copy of its first parent (then only mutated).
//  - Elitism: the `elite_count` best candidates pass unchanged into the next generation and are
//    not evaluated again (objectives are deterministic). Default 2: the best design is never
//    lost, so the best fitness never decreases, and neither is the runner-up it is crossed with
//    most often, while 38 of 40 slots keep exploring.
//  - Stagnation: with stagnation_generations = G > 0, the run stops after generation g >= G when
//    mean(g) - mean(g - G) <= stagnation_epsilon * |mean(g - G)|.
//  - Determinism: the offspring in slot s of generation g is bred from stream
//    (seed, g, s, Breed) and evaluated with stream (seed, g, s, Evaluate); the initial genome of
//    slot s comes from (seed, 0, s, Initialise). Nothing depends on the thread count or on the
//    order in which threads finish, so a seed gives the same run for any `threads`.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "stages/optimise/genome.hpp"
#include "stages/optimise/objective.hpp"

namespace endoproto {

struct GaSettings {
  int population = 40;   // >= 2
  int generations = 80;  // >= 1: steps after the initial population
  std::uint64_t seed = 1;
  int threads = 0;  // <= 0: one per CPU the process may run on (available_cpus)
  int tournament_size = 3;
  double crossover_rate = 0.9;
  MutationRates mutation;
  int elite_count = 2;  // in [0, population)
  int stagnation_generations = 0;  // 0: run all generations
  double stagnation_epsilon = 1e-3;
};

struct Individual {
  Genome genome;
  Evaluation evaluation;
};

// One row of the history: the population after generation `generation` (0 = the initial one).
struct GenerationRecord {
  int generation = 0;
  double best = 0.0, mean = 0.0, worst = 0.0;  // fitness over the population
  double diversity = 0.0;  // mean pairwise Objective::distance, in [0, 1] (over a strided sample of 1415
                           // individuals, 10^6 pairs, in a larger population)
  long evaluations = 0;                        // objective calls so far
  double wall_time_s = 0.0;                    // since the run started
};

struct GaResult {
  std::vector<Individual> population;  // the last population, best first
  Individual best;                     // best candidate met during the run
  std::vector<GenerationRecord> history;
  long evaluations = 0;
  double wall_time_s = 0.0;
  double cpu_time_s = 0.0;  // of the whole process during the run, all threads
  bool stopped_on_stagnation = false;
  int threads = 0;  // workers that evaluated
};

// Throws std::invalid_argument naming the setting ("population: must be at least 2 (got 0)").
void validate_ga_settings(const GaSettings& settings);

// A run after a generation: all it needs to go on as if it had never stopped (every random
// stream is a function of the seed, the generation and the slot, so no generator state is kept).
struct GaState {
  int generation = 0;                  // generations done, 0: the initial population evaluated
  std::vector<Individual> population;  // best first
  Individual best;
  std::vector<GenerationRecord> history;  // generations 0..generation
  long evaluations = 0;
  bool stopped_on_stagnation = false;
};

// One generation's evaluations: slots[i] of `individuals`, each with its own stream
// (seed, generation, slot, Evaluate). evaluate_here(i, worker) evaluates the i-th in this process
// on workspace `worker` (in [0, workers)); an evaluator may instead evaluate elsewhere and store
// the same Evaluation (a distributed run).
struct EvaluationBatch {
  int generation = 0;
  std::vector<Individual>* individuals = nullptr;
  std::vector<std::size_t> slots;
};
class BatchEvaluator {
 public:
  virtual ~BatchEvaluator() = default;
  // The workspaces evaluate_here may be called with (Objective::prepare_workers).
  virtual int workers() const = 0;
  // The threads that evaluate in this process (GaResult::threads).
  virtual int threads() const { return workers(); }
  virtual void evaluate(EvaluationBatch& batch, const std::function<void(std::size_t, int)>& evaluate_here) = 0;
};

// The evaluation of unit slot `unit_slot` = slot * objective.units() + unit of a generation (a
// batch's slots when the objective has several units), with the slot's stream (seed,
// generation, slot, Evaluate): the same wherever it runs.
Evaluation evaluate_unit_slot(const Objective& objective, const Genome& genome, std::uint64_t seed, int generation,
                              std::uint64_t unit_slot, int worker);

struct GaHooks {
  std::function<void(const GenerationRecord&)> on_generation;  // progress display
  std::function<void(const GaState&)> on_state;                 // after each generation: a checkpoint
  const GaState* resume = nullptr;   // continue this state (initial genomes are then ignored)
  BatchEvaluator* evaluator = nullptr;  // default: the run's threads
};

// Runs the algorithm. `initial` genomes (at most settings.population, each valid for the
// objective's layout, else FormatError naming "initial[i]") fill the first slots of the initial
// population; random genomes fill the rest. `on_generation` is called after each generation
// (progress display).
GaResult run_genetic_algorithm(Objective& objective, const GaSettings& settings,
                               const std::vector<Genome>& initial = {},
                               const std::function<void(const GenerationRecord&)>& on_generation = {});
// The same with checkpoints, a resumed state and another evaluator. A resumed state must come
// from a run of the same objective and settings (its population size and generation are checked,
// std::invalid_argument "resume: ..."); the result is then the uninterrupted run's.
GaResult run_genetic_algorithm(Objective& objective, const GaSettings& settings, const std::vector<Genome>& initial,
                               const GaHooks& hooks);

// Index in [0, population_size) of a tournament winner, for a population sorted best first.
int tournament_select(int population_size, int tournament_size, RandomStream& rng);

}  // namespace endoproto
