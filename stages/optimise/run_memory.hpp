// The optimiser's peak memory as a function of its settings, so that a run beyond
// --max-memory-mb is refused before anything is allocated (a population of 10^8 would take tens
// of GiB). What grows with the settings, per process:
//   individuals  two generations (the population and the one being bred), each individual its
//                genome's and figures' heap blocks (glibc: 16-byte steps, 32 at least) and the
//                structs around them; plus the initial genomes, the slot lists and, for
//                --population-out, the JSON text and document of the last population; for
//                --checkpoint, the state's bytes
//   units        (--cases) per individual and case a copy of the genome and the case's figures
//   generations  the history (a record and a CSV line each)
//   ranks        (MPI) the master's per-rank message buffers
// on top of the program's base (memory_model("endoproto-optimise"): libraries and the grid).
// Measured by max RSS at level 1 on the aorta (the program's base: 29 MiB): 10^4 individuals take
// 8 MiB more (the estimate: 9), and 19 MiB more again with --population-out and --checkpoint (the
// estimate: 36): the estimate errs on the side of refusing.
#pragma once

#include <cstdint>
#include <string>

#include "stages/optimise/genome.hpp"

namespace endoproto {

struct RunMemorySettings {
  int population = 0;
  int generations = 0;
  int figures = 0;  // the objective's figure count
  int units = 1;    // Objective::units: beyond 1, a generation's units are copies of its genomes
  bool population_out = false;
  bool checkpoint = false;
  int ranks = 1;
  double base_mb = 0.0;  // the program's base and the grid (memory_limit.hpp's model)
};

// Estimated peak resident memory, MiB.
double estimate_run_memory_mb(const GenomeLayout& layout, const RunMemorySettings& s);

// Throws std::runtime_error with one line ("--population 100000000 and --generations 1 need about
// 52000 MiB, beyond the memory budget of 16000 MiB (--max-memory-mb or ENDOPROTO_MAX_MEMORY_MB)")
// when the estimate exceeds budget_mb.
void check_run_memory(const GenomeLayout& layout, const RunMemorySettings& s, std::int64_t budget_mb);

}  // namespace endoproto
