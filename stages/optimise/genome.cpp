#include "stages/optimise/genome.hpp"

#include <algorithm>
#include <cmath>

#include "formats/error.hpp"

namespace endoproto {

void validate_genome(const GenomeLayout& layout, const Genome& g, std::string_view where) {
  if (g.bits.size() != static_cast<std::size_t>(layout.bit_count()))
    fail(where, "genome.bits",
         "expected " + std::to_string(layout.bit_count()) + " bits, got " + std::to_string(g.bits.size()));
  for (std::size_t i = 0; i < g.bits.size(); ++i)
    if (g.bits[i] > 1) fail(where, "genome.bits[" + std::to_string(i) + "]", "expected 0 or 1");
  if (g.integers.size() != layout.integers.size())
    fail(where, "genome.integers",
         "expected " + std::to_string(layout.integers.size()) + " values, got " + std::to_string(g.integers.size()));
  for (std::size_t i = 0; i < g.integers.size(); ++i) {
    const IntegerGeneSpec& s = layout.integers[i];
    if (g.integers[i] < s.min || g.integers[i] > s.max)
      fail(where, "genome." + s.name,
           "must lie in [" + std::to_string(s.min) + ", " + std::to_string(s.max) + "] (got " +
               std::to_string(g.integers[i]) + ")");
  }
  if (g.reals.size() != layout.reals.size())
    fail(where, "genome.reals",
         "expected " + std::to_string(layout.reals.size()) + " values, got " + std::to_string(g.reals.size()));
  for (std::size_t i = 0; i < g.reals.size(); ++i) {
    const RealGeneSpec& s = layout.reals[i];
    if (!std::isfinite(g.reals[i]) || g.reals[i] < s.min || g.reals[i] > s.max)
      fail(where, "genome." + s.name,
           "must lie in [" + std::to_string(s.min) + ", " + std::to_string(s.max) + "] " + s.unit + " (got " +
               std::to_string(g.reals[i]) + ")");
  }
}

Genome random_genome(const GenomeLayout& layout, RandomStream& rng) {
  Genome g;
  g.bits.resize(static_cast<std::size_t>(layout.bit_count()));
  for (auto& b : g.bits) b = static_cast<std::uint8_t>(rng.next_u64() >> 63);
  for (const IntegerGeneSpec& s : layout.integers) g.integers.push_back(rng.uniform_int(s.min, s.max));
  for (const RealGeneSpec& s : layout.reals) g.reals.push_back(s.min + (s.max - s.min) * rng.uniform());
  return g;
}

Genome uniform_crossover(const GenomeLayout& layout, const Genome& a, const Genome& b, RandomStream& rng) {
  Genome c = a;
  const int w = layout.bits_per_gene;
  for (int gene = 0; gene < layout.bit_genes; ++gene)
    if (rng.next_u64() >> 63)
      std::copy_n(b.bits.begin() + gene * w, w, c.bits.begin() + gene * w);
  for (std::size_t i = 0; i < c.integers.size(); ++i)
    if (rng.next_u64() >> 63) c.integers[i] = b.integers[i];
  for (std::size_t i = 0; i < c.reals.size(); ++i)
    if (rng.next_u64() >> 63) c.reals[i] = b.reals[i];
  return c;
}

void mutate(const GenomeLayout& layout, const MutationRates& rates, Genome& g, RandomStream& rng) {
  for (auto& b : g.bits)
    if (rng.bernoulli(rates.bit_flip)) b ^= 1u;
  for (std::size_t i = 0; i < g.integers.size(); ++i) {
    if (!rng.bernoulli(rates.integer_change)) continue;
    const IntegerGeneSpec& s = layout.integers[i];
    if (s.max == s.min) continue;
    const long spread = std::max(1L, rates.integer_spread);
    long step = rng.uniform_int(1, spread);
    if (rng.next_u64() >> 63) step = -step;
    // Reflected at the bounds, so that a gene at its limit still moves when it mutates.
    long v = g.integers[i] + step;
    if (v < s.min || v > s.max) v = g.integers[i] - step;
    g.integers[i] = std::clamp(v, s.min, s.max);
  }
  for (std::size_t i = 0; i < g.reals.size(); ++i) {
    if (!rng.bernoulli(rates.real_change)) continue;
    const RealGeneSpec& s = layout.reals[i];
    g.reals[i] = std::clamp(g.reals[i] + rates.real_sigma_fraction * (s.max - s.min) * rng.normal(), s.min, s.max);
  }
}

double genome_distance(const GenomeLayout& layout, const Genome& a, const Genome& b) {
  const int genes = layout.gene_count();
  if (genes == 0) return 0.0;
  double sum = 0.0;
  for (std::size_t i = 0; i < a.bits.size(); ++i) sum += a.bits[i] != b.bits[i];
  if (layout.bits_per_gene > 0) sum /= layout.bits_per_gene;
  for (std::size_t i = 0; i < a.integers.size(); ++i) {
    const double range = double(layout.integers[i].max - layout.integers[i].min);
    if (range > 0) sum += std::abs(double(a.integers[i] - b.integers[i])) / range;
  }
  for (std::size_t i = 0; i < a.reals.size(); ++i) {
    const double range = layout.reals[i].max - layout.reals[i].min;
    if (range > 0) sum += std::abs(a.reals[i] - b.reals[i]) / range;
  }
  return sum / genes;
}

unsigned bit_gene_value(const GenomeLayout& layout, const Genome& g, int gene) {
  unsigned v = 0;
  const int w = layout.bits_per_gene;
  for (int k = 0; k < w; ++k) v = (v << 1) | g.bits[static_cast<std::size_t>(gene * w + k)];
  return v;
}

void set_bit_gene_value(const GenomeLayout& layout, Genome& g, int gene, unsigned value) {
  const int w = layout.bits_per_gene;
  for (int k = 0; k < w; ++k)
    g.bits[static_cast<std::size_t>(gene * w + k)] = static_cast<std::uint8_t>((value >> (w - 1 - k)) & 1u);
}

}  // namespace endoproto
