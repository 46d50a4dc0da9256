// Where a mechanical level starts (from --init) and what it hands on (--population-out).
//
// Level 2 starts from level 1's last generation (the population that level 1's --population-out
// wrote): the lengths table is its distinct link-length lists, best first; slot 0 of the initial
// population is the reference (the best level-1 lengths with the base design's own actuator and
// joint parameters: ChainDesign's defaults unless the base design sets others), slot s < M the
// s-th level-1 chain with parameters drawn uniformly in their ranges from the stream
// (seed, 0, s, Initialise), the engine's own stream for that slot; the GA draws the remaining
// slots at random. A level-2 population restarts level 2 as it is.
// Level 3 starts from a level-2 population (level 1's lengths with level 2's parameters, as its
// lengths table and genomes carry them), best first; its last slot is the reference, so that the
// full-mechanical optimum is never worse than the design level 1 found with default actuators. A
// level-3 population restarts level 3.
// Either level also starts from a ChainDesign (a lengths table of its one chain; the design is
// the reference and the base). A level-1 population cannot start level 3 (it has no tuned
// parameters) and a level-2 or level-3 population cannot start level 1.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/mechanical_objective.hpp"
#include "stages/optimise/population_file.hpp"
#include "stages/optimise/trajectory.hpp"

namespace endoproto {

struct MechanicalStart {
  ChainDesign base;             // the fields every candidate shares
  LengthsTable table;
  Genome reference;             // table entry 0 with the base design's own parameters
  std::vector<Genome> initial;  // the initial population's first slots
};

// Throws FormatError naming the --init file and the field, before any evaluation, for: no
// --init ("--init"), a population of the wrong level ("level"), a level-1 layout that cannot be
// decoded (level1 population: "layout...", "individuals[i].genome..."), a real-gene layout other
// than mechanical_real_genes() ("layout.reals[i]"), a genome out of the layout
// ("individuals[i].genome..."), a base design whose parameters lie outside the genes' ranges
// ("base_design.sma.lever_arm_mm", ...), or a chain of the table the design validation refuses
// ("layout.lengths_table[i]").
MechanicalStart mechanical_start(const OptimiseInit& init, int level, const Trajectory& trajectory, int population,
                                 std::uint64_t seed);

std::string mechanical_population_json_text(const MechanicalObjective& objective,
                                            const std::vector<Individual>& population, int generation,
                                            std::uint64_t seed);

}  // namespace endoproto
