// What a level-1 run hands back: the best design as a ChainDesign the simulator takes as it is,
// the per-generation history (CSV) and the report (JSON).
//
// History CSV: a header line, then one row per generation (0 = the initial population):
//   generation,best,mean,worst,diversity,evaluations,wall_time_s
// Report JSON keys that scripts rely on: level, population, generations (run), evaluations,
// seed, threads, wall_time_s, evaluations_per_s, and best {f, n_links, link_lengths_mm,
// total_length_mm, reached_index, target_index, max_distance_mm, mean_distance_mm}; plus
// cpu_time_s (all threads), the settings and the trajectory, for the record. Points are LPS mm.
#pragma once

#include <string>

#include "formats/chain_design.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"

namespace endoproto {

// The base design with links.lengths_mm replaced by the best lengths, a name and a description
// stating where they come from.
ChainDesign level1_best_design(const ChainDesign& base, const Level1Figures& best, std::uint64_t seed);

std::string history_csv_text(const std::vector<GenerationRecord>& history);

struct Level1RunInfo {
  const Level1Objective* objective = nullptr;
  const GaSettings* settings = nullptr;
  const GaResult* result = nullptr;
  int threads = 0;                 // workers used
  std::string centreline;          // input path, for the record
  std::string init;                // --init path or empty
};
std::string level1_report_json_text(const Level1RunInfo& info);

}  // namespace endoproto
