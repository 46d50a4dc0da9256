// How endoproto-optimise runs its genetic algorithm, beyond the settings of the search: within a
// memory budget, with checkpoints (--checkpoint, --resume: stages/optimise/checkpoint_file.hpp)
// and over MPI ranks (stages/optimise/mpi_run.hpp). Every rank runs the same command line up to
// the search; rank 0 then runs it and writes the outputs, the others evaluate for it.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/mpi_run.hpp"

namespace endoproto {

// The settings a run's results depend on, one "name=value" line each, for a checkpoint and for
// the ranks' handshake. `extra` holds the level's own settings and input digests.
std::string run_key(int level, const GaSettings& settings, const std::vector<std::pair<std::string, std::string>>& extra);

struct RunControl {
  std::string checkpoint_path;  // empty: none
  std::string resume_path;      // empty: a fresh run
  std::string key;              // run_key of this run
  MpiRun* mpi = nullptr;        // null: one process
  bool population_out = false;  // for the memory estimate
  double base_mb = 0.0;         // the program's base and the grid, MiB
};

// The ranks taking part (1 without MPI).
inline int run_ranks(const RunControl& c) { return c.mpi ? c.mpi->size() : 1; }

// Refuses (std::runtime_error, one line) a run whose estimated peak exceeds the memory budget
// (cli::memory_budget_mb), for genomes of `layout` with `figures` figures, evaluated in `units`
// units (Objective::units): called before the population's genomes are made.
void check_memory(const GenomeLayout& layout, int figures, const GaSettings& settings, const RunControl& control,
                  int units = 1);

// Runs the search: on rank 0 (or without MPI) returns its result; on another rank serves
// evaluations and returns nullopt, with the exit code in *worker_exit.
std::optional<GaResult> run_controlled(Objective& objective, const GaSettings& settings,
                                       const std::vector<Genome>& initial,
                                       const std::function<void(const GenerationRecord&)>& on_generation,
                                       const RunControl& control, int* worker_exit);

}  // namespace endoproto
