#include "stages/optimise/run_control.hpp"

#include <cstdio>
#include <cstdlib>

#include "stages/common/available_cpus.hpp"
#include "stages/common/memory_limit.hpp"
#include "stages/optimise/checkpoint_file.hpp"
#include "stages/optimise/run_memory.hpp"

namespace endoproto {

namespace {

std::string number(double v) {
  char t[32];
  std::snprintf(t, sizeof t, "%.17g", v);
  return t;
}

}  // namespace

bool mpi_launched() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(name) != nullptr) return true;
  const char* procid = std::getenv("SLURM_PROCID");
  const char* ntasks = std::getenv("SLURM_NTASKS");
  return procid != nullptr && ntasks != nullptr && std::atoi(ntasks) > 1;
}

std::string run_key(int level, const GaSettings& s, const std::vector<std::pair<std::string, std::string>>& extra) {
  std::string k = "level=" + std::to_string(level) + "\n";
  const auto add = [&](const std::string& name, const std::string& value) { k += name + "=" + value + "\n"; };
  add("seed", std::to_string(s.seed));
  add("population", std::to_string(s.population));
  add("tournament", std::to_string(s.tournament_size));
  add("crossover_rate", number(s.crossover_rate));
  add("bit_flip", number(s.mutation.bit_flip));
  add("count_mutation", number(s.mutation.integer_change));
  add("integer_spread", std::to_string(s.mutation.integer_spread));
  add("real_mutation", number(s.mutation.real_change));
  add("real_sigma_fraction", number(s.mutation.real_sigma_fraction));
  add("elite", std::to_string(s.elite_count));
  add("stagnation", std::to_string(s.stagnation_generations));
  add("stagnation_eps", number(s.stagnation_epsilon));
  for (const auto& [name, value] : extra) add(name, value);
  return k;
}

void check_memory(const GenomeLayout& layout, int figures, const GaSettings& settings, const RunControl& c,
                  int units) {
  RunMemorySettings m;
  m.population = settings.population;
  m.generations = settings.generations;
  m.figures = figures;
  m.units = units;
  m.population_out = c.population_out;
  m.checkpoint = !c.checkpoint_path.empty() || !c.resume_path.empty();
  m.ranks = run_ranks(c);
  m.base_mb = c.base_mb;
  check_run_memory(layout, m, cli::memory_budget_mb());
}

std::optional<GaResult> run_controlled(Objective& objective, const GaSettings& settings,
                                       const std::vector<Genome>& initial,
                                       const std::function<void(const GenerationRecord&)>& on_generation,
                                       const RunControl& c, int* worker_exit) {
  check_memory(objective.layout(), static_cast<int>(objective.figure_names().size()), settings, c, objective.units());

  const int threads = settings.threads > 0 ? settings.threads : available_cpus();
  std::unique_ptr<BatchEvaluator> distributed;
  if (c.mpi) {
    if (!c.mpi->handshake(c.key, threads)) {
      *worker_exit = 1;
      return std::nullopt;
    }
    if (c.mpi->rank() != 0) {
      *worker_exit = c.mpi->serve(objective, settings, threads);
      return std::nullopt;
    }
    distributed = c.mpi->master_evaluator(threads);
  }
  std::optional<GaState> resumed;
  if (!c.resume_path.empty()) resumed = read_checkpoint(c.resume_path, c.key);
  GaHooks hooks;
  hooks.on_generation = on_generation;
  hooks.resume = resumed ? &*resumed : nullptr;
  hooks.evaluator = distributed.get();
  if (!c.checkpoint_path.empty())
    hooks.on_state = [&](const GaState& st) { write_checkpoint(c.checkpoint_path, st, c.key); };
  return run_genetic_algorithm(objective, settings, initial, hooks);
}

}  // namespace endoproto
