// Files of the optimise stage: a saved population (to continue a run, or to initialise the next
// level from the last generation), and the --init reader that takes either a ChainDesign or a
// population.
//
// Population JSON (written atomically through formats/file_io.hpp):
//   {"format": "endoproto-ga-population", "version": 1, "level": 1, "generation": G, "seed": S,
//    "layout": {"max_links": 40, "length_bits": 3, "min_length_mm": 4, "length_step_mm": 2},
//    "base_design": {ChainDesign JSON: every field but the lengths of the individuals},
//    "individuals": [{"f": ..., "n_links": ..., "link_lengths_mm": [...],
//                     "genome": {"bits": "0110...", "integers": [n_links], "reals": []}}, ...]}
// best first. "bits" is the whole genome, unexpressed link genes included; f, n_links and
// link_lengths_mm are for readers and are recomputed, not trusted, when the file is read back.
// Levels 2 and 3 (mechanical_genes.hpp) write "level": 2 or 3 and
//    "layout": {"lengths_table": [[mm, ...], ...], "reals": [{"name", "unit", "min", "max"}, ...]},
//    individuals with "genome": {"bits": "", "integers": [lengths index], "reals": [...]}, and
// "base_design" the design whose other fields every individual shares.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "formats/chain_design.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"

namespace endoproto {

// What --init holds before the objective exists (the objective needs the base design's joint
// limit; the genomes need the objective's layout).
struct OptimiseInit {
  std::filesystem::path path;  // empty: no --init
  ChainDesign base_design;     // the design whose lengths the optimiser replaces
  bool is_population = false;
  int level = 0;  // a population's level (1, 2 or 3)
  // A design: its own lengths, the seed of the initial population.
  std::vector<double> design_lengths_mm;
  // A population: its layout and genomes, checked against the objective by initial_genomes.
  int max_links = 0;
  double min_length_mm = 0.0, length_step_mm = 0.0;
  int length_bits = 0;
  std::vector<Genome> genomes;
  // A level-2 or level-3 population: its lengths table and real-gene layout.
  std::vector<std::vector<double>> lengths_table;
  std::vector<RealGeneSpec> real_genes;
};

// The default base design when there is no --init: ChainDesign's documented defaults, which
// samples/designs/default.json spells out (31 links of 6 mm, follow controller).
ChainDesign default_base_design();

// Reads --init (files up to 64 MiB). Throws FormatError naming the file and the field for an
// unreadable file, a format that is neither "endoproto-chain-design" nor
// "endoproto-ga-population", a level other than 1, 2 or 3, or a malformed individual; and for a
// design whose joints.axis_pattern is not alternate_xy (the link count varies between
// candidates, an explicit axis list cannot follow it).
OptimiseInit read_optimise_init(const std::filesystem::path& path);

// The initial genomes for the objective: the design's lengths encoded (FormatError naming
// "links.lengths_mm[i]" when a length is off the genome's grid), or the population's genomes
// (FormatError naming "layout..." when its layout differs from the objective's, or
// "individuals[i].genome..." for an invalid genome, "level" for a level-2 or level-3
// population). At most `population` genomes are kept.
std::vector<Genome> initial_genomes(const OptimiseInit& init, const Level1Objective& objective, int population);

std::string population_json_text(const Level1Objective& objective, const std::vector<Individual>& population,
                                 const ChainDesign& base_design, int generation, std::uint64_t seed);
void write_population(const std::filesystem::path& path, const Level1Objective& objective,
                      const std::vector<Individual>& population, const ChainDesign& base_design, int generation,
                      std::uint64_t seed);

}  // namespace endoproto
