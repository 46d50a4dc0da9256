// What a run hands back: the best design as a ChainDesign the simulator takes as it is,
// the per-generation history (CSV) and the report (JSON).
//
// History CSV: a header line, then one row per generation (0 = the initial population):
//   generation,best,mean,worst,diversity,evaluations,wall_time_s
// Level-1 report JSON keys that scripts rely on: level, population, generations (run), evaluations,
// seed, threads, ranks (MPI processes), wall_time_s, evaluations_per_s, and best {f, n_links, link_lengths_mm,
// total_length_mm, reached_index, target_index, max_distance_mm, mean_distance_mm}; plus
// cpu_time_s (all threads), the settings and the trajectory, for the record. Points are LPS mm.
#pragma once

#include <string>

#include "formats/chain_design.hpp"
#include "stages/optimise/cohort_objective.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/mechanical_objective.hpp"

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
  int ranks = 1;                   // MPI processes (1: none)
  std::string centreline;          // input path, for the record
  std::string init;                // --init path or empty
};
std::string level1_report_json_text(const Level1RunInfo& info);

// endoproto-optimise --cases at level 1: the header keys, aggregate ("mean" or "worst"),
// cases_file, best {score (the aggregate of the cases' scores), n_links, link_lengths_mm,
// total_length_mm, reached_every_target}, cases [{name, score (f / target_index,
// cohort_objective.hpp), the level-1 best keys but the lengths, trajectory}] (the best design on
// each case, in case order) and spread {score, f, reached_index, max_distance_mm,
// mean_distance_mm, dist: {min, mean, max} over the cases}.
template <class CohortObjectiveType>
struct CohortInfo {
  const CohortObjectiveType* objective = nullptr;
  const GaSettings* settings = nullptr;
  const GaResult* result = nullptr;
  int threads = 0;
  int ranks = 1;
  std::string cases_file;                // input path, for the record
  std::vector<std::string> centrelines;  // per case
  std::string init;
};
using CohortRunInfo = CohortInfo<CohortLevel1Objective>;
std::string cohort_level1_report_json_text(const CohortRunInfo& info);

// Levels 2 and 3. BEST.json is the decoded best candidate (mechanical_genes.hpp). The report
// has the level-1 keys (best.f, n_links, link_lengths_mm, total_length_mm, reached_index,
// target_index, max_distance_mm, mean_distance_mm: here from the simulated run), and in best the
// simulation report's keys of endoproto-simulate for the run in the duct (controller, links,
// dt_s, integrator, simulated_time_s, wall_time_s, real_time_factor, steps, reached_depth_mm,
// reached_target, time_to_target_s, stalled, stall_time_s, max_contact_force_N,
// mean_contact_force_N, contact_impulse_Ns, max_penetration_mm, max_self_overlap_mm,
// max_centreline_deviation_mm, sma_energy_J), with depth_mm and duration_s, the options that
// run it again; level 2 adds best.step_order (the Figure 4 experiment's figures). best.cost and
// best.terms break the objective down; best.parameters lists the genes. "reference" holds the
// same for the reference design (level 1's best lengths with the base design's parameters) and
// "improvement" compares: cost_reference, cost_best, cost_reduction = 1 - cost_best /
// cost_reference, f_reference, f_best, f_ratio = f_best / f_reference.
ChainDesign mechanical_best_design(const MechanicalObjective& objective, const Genome& best,
                                   const MechanicalFigures& figures, std::uint64_t seed);

struct MechanicalRunInfo {
  const MechanicalObjective* objective = nullptr;
  const GaSettings* settings = nullptr;
  const GaResult* result = nullptr;
  int threads = 0;
  int ranks = 1;
  std::string centreline, grid, init;  // input paths, for the record
  std::string duct_motion;             // --duct-motion, or empty
  MechanicalFigures reference;         // evaluate_design of the reference
  Genome reference_genome;
};
// With a moving duct, trajectory.duct_motion holds the motion as endoproto-simulate's report
// does (formats' duct_motion_json_text) and trajectory.duct_motion_file its path; null without.
std::string mechanical_report_json_text(const MechanicalRunInfo& info);

// endoproto-optimise --cases at levels 2 and 3: the header keys, aggregate, cases_file, best
// {score (the aggregate of the cases' f), n_links, link_lengths_mm, total_length_mm,
// parameters, reached_every_target}, cases [{name, score (the case's f), the level's candidate
// keys as in "best" of a single run but the design's, reference_cost, trajectory (with its grid
// and duct_motion)}] (the best design on each case, in case order), spread {f, cost,
// reach_fraction, max_distance_mm, max_contact_force_N, mean_contact_force_N, sma_energy_J:
// {min, mean, max} over the cases}, objective and ga as a single run's.
struct CohortMechanicalRunInfo : CohortInfo<CohortMechanicalObjective> {
  std::vector<std::string> grids, duct_motions;  // per case (empty: none)
  std::vector<MechanicalFigures> reference;      // per case: evaluate_design of the reference
};
std::string cohort_mechanical_report_json_text(const CohortMechanicalRunInfo& info);

}  // namespace endoproto
