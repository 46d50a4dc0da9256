#include "stages/optimise/run_memory.hpp"

#include <cstdio>
#include <stdexcept>

#include "stages/optimise/genetic_algorithm.hpp"

namespace endoproto {

namespace {

// glibc malloc's block for n bytes: n + 8 rounded up to 16, at least 32; nothing for n = 0.
double block(double n) {
  if (n <= 0.0) return 0.0;
  const double b = 16.0 * static_cast<double>(static_cast<long long>((n + 8.0 + 15.0) / 16.0));
  return b < 32.0 ? 32.0 : b;
}

}  // namespace

double estimate_run_memory_mb(const GenomeLayout& layout, const RunMemorySettings& s) {
  const double bits = layout.bit_count(), ints = double(layout.integers.size()), reals = double(layout.reals.size());
  const double genome = sizeof(Genome) + block(bits) + block(8.0 * ints) + block(8.0 * reals);
  const double individual = sizeof(Individual) - sizeof(Genome) + genome + block(8.0 * s.figures);
  const double n = s.population;
  // Two generations, the initial genomes, the slot lists (8 bytes a slot each).
  double bytes = n * (2.0 * individual + genome + 16.0);
  // The last population as JSON: per individual its text (the genes as digits and the figures)
  // and the document (16 bytes a value, an object node of about 80 bytes a key).
  if (s.population_out) bytes += n * (3.0 * (bits + 20.0 * (ints + reals + s.figures)) + 80.0 * 8.0 + 48.0 * bits / 3.0);
  // A checkpoint's bytes, made from the state while it is held.
  if (s.checkpoint) bytes += n * (bits + 8.0 * (ints + reals + s.figures) + 40.0);
  if (s.units > 1)
    bytes += n * s.units * (sizeof(Individual) - sizeof(Genome) + genome + block(8.0 * s.figures / s.units));
  bytes += double(s.generations + 1) * (sizeof(GenerationRecord) + 160.0);
  bytes += double(s.ranks) * 64.0 * 1024.0;
  return s.base_mb + bytes / (1024.0 * 1024.0);
}

void check_run_memory(const GenomeLayout& layout, const RunMemorySettings& s, std::int64_t budget_mb) {
  const double need = estimate_run_memory_mb(layout, s);
  if (need <= double(budget_mb)) return;
  char text[320];
  std::snprintf(text, sizeof text,
                "--population %d and --generations %d need about %.0f MiB, beyond the memory budget of %lld MiB "
                "(--max-memory-mb or ENDOPROTO_MAX_MEMORY_MB)",
                s.population, s.generations, need, static_cast<long long>(budget_mb));
  throw std::runtime_error(text);
}

}  // namespace endoproto
