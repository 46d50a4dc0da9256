// Genomes of the genetic algorithm and their variation operators, for every optimisation level.
//
// A genome has up to three kinds of genes, laid out by a GenomeLayout:
//  - bit genes: `bit_genes` genes of `bits_per_gene` bits each (level 1: one 3-bit length code
//    per link);
//  - integer genes, each in its own [min, max] (level 1: the number of used links);
//  - real genes, each in its own [min, max] (levels 2 and 3: actuator and joint parameters such
//    as SMA spring size, lever arm, sheath stiffness and damping, controller gains).
// The operators work gene by gene and know nothing of what a gene means; the Objective decodes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "stages/optimise/random_stream.hpp"

namespace endoproto {

struct IntegerGeneSpec {
  std::string name;
  long min = 0, max = 0;  // inclusive
};

struct RealGeneSpec {
  std::string name;
  std::string unit;  // as in the ChainDesign field the gene sets ("mm", "W_per_rad", ...)
  double min = 0.0, max = 0.0;
};

struct GenomeLayout {
  int bit_genes = 0;
  int bits_per_gene = 0;
  std::vector<IntegerGeneSpec> integers;
  std::vector<RealGeneSpec> reals;

  int bit_count() const { return bit_genes * bits_per_gene; }
  int gene_count() const {
    return bit_genes + static_cast<int>(integers.size()) + static_cast<int>(reals.size());
  }
};

struct Genome {
  std::vector<std::uint8_t> bits;  // bit_count() values, each 0 or 1; gene g is bits [g*w, g*w+w)
  std::vector<long> integers;
  std::vector<double> reals;

  bool operator==(const Genome&) const = default;
};

// Per-gene probabilities of the non-deterministic mutation.
struct MutationRates {
  // Probability that each bit flips. Default 0.03: about one flip per three 3-bit link genes
  // in use, enough to keep exploring lengths late in a run without destroying good chains.
  double bit_flip = 0.03;
  // Probability that an integer gene moves; it then moves by a uniform non-zero step in
  // [-spread, spread] (clamped to its range). Default 0.2 and spread 2: the link count drifts by
  // one or two links at a time, which keeps the chain's reach while the lengths adapt.
  double integer_change = 0.2;
  long integer_spread = 2;
  // Probability that a real gene moves; it then moves by a normal step of sigma = fraction of
  // its range (clamped). Default 0.1 and 0.1.
  double real_change = 0.1;
  double real_sigma_fraction = 0.1;
};

// Throws FormatError(where, "genome...", ...) when the genome does not match the layout
// (sizes, bits not 0/1, values out of range or not finite).
void validate_genome(const GenomeLayout& layout, const Genome& g, std::string_view where);

// Every gene uniform in its range, every bit fair.
Genome random_genome(const GenomeLayout& layout, RandomStream& rng);

// Uniform crossover on genes: each gene (a whole bit gene, an integer, a real) of the child is
// taken from parent a or b with probability 1/2 each.
Genome uniform_crossover(const GenomeLayout& layout, const Genome& a, const Genome& b, RandomStream& rng);

// Applies MutationRates in place.
void mutate(const GenomeLayout& layout, const MutationRates& rates, Genome& g, RandomStream& rng);

// Mean per-gene difference in [0, 1]: a bit gene counts its differing bits / bits_per_gene,
// an integer or real gene |a - b| / range. 0 for identical genomes.
double genome_distance(const GenomeLayout& layout, const Genome& a, const Genome& b);

// Value of bit gene `gene` read most-significant bit first.
unsigned bit_gene_value(const GenomeLayout& layout, const Genome& g, int gene);
void set_bit_gene_value(const GenomeLayout& layout, Genome& g, int gene, unsigned value);

}  // namespace endoproto
