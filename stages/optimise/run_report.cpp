#include "stages/optimise/run_report.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <sstream>

namespace endoproto {

namespace {

// Shortest round-tripping decimal, so that the CSV holds the exact values a test compares.
std::string num(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", x);
  return buffer;
}

}  // namespace

ChainDesign level1_best_design(const ChainDesign& base, const Level1Figures& best, std::uint64_t seed) {
  ChainDesign d = base;
  d.links.lengths_mm = best.link_lengths_mm;
  d.name = "optimised-level1";
  std::ostringstream s;
  s.precision(6);
  s << "Level-1 (geometric) genetic optimisation, seed " << seed << ": " << best.n_links << " links, "
    << best.total_length_mm << " mm, f = " << best.f << ", reached index " << best.reached_index << " of "
    << best.target_index << ", max distance to the trajectory " << best.max_distance_mm
    << " mm. Every field but the lengths is from the base design" << (base.name.empty() ? "" : " '" + base.name + "'")
    << ".";
  d.description = s.str();
  return d;
}

std::string history_csv_text(const std::vector<GenerationRecord>& history) {
  std::string out = "generation,best,mean,worst,diversity,evaluations,wall_time_s\n";
  for (const GenerationRecord& r : history) {
    out += std::to_string(r.generation) + "," + num(r.best) + "," + num(r.mean) + "," + num(r.worst) + "," +
           num(r.diversity) + "," + std::to_string(r.evaluations) + "," + num(r.wall_time_s) + "\n";
  }
  return out;
}

std::string level1_report_json_text(const Level1RunInfo& info) {
  const Level1Objective& o = *info.objective;
  const GaSettings& s = *info.settings;
  const GaResult& r = *info.result;
  const Level1Figures best = o.figures(r.best.genome, r.best.evaluation);
  const Level1Settings& l1 = o.settings();
  const Trajectory& t = o.follower().trajectory();
  using json = nlohmann::ordered_json;
  json j;
  j["format"] = "endoproto-optimise-report";
  j["version"] = 1;
  j["level"] = 1;
  j["population"] = s.population;
  j["generations"] = static_cast<int>(r.history.size()) - 1;
  j["generations_requested"] = s.generations;
  j["stopped_on_stagnation"] = r.stopped_on_stagnation;
  j["evaluations"] = r.evaluations;
  j["seed"] = s.seed;
  j["threads"] = info.threads;
  j["wall_time_s"] = r.wall_time_s;
  j["evaluations_per_s"] = r.wall_time_s > 0.0 ? double(r.evaluations) / r.wall_time_s : 0.0;
  j["cpu_time_s"] = r.cpu_time_s;
  j["best"] = {{"f", best.f},
               {"n_links", best.n_links},
               {"link_lengths_mm", best.link_lengths_mm},
               {"total_length_mm", best.total_length_mm},
               {"reached_index", best.reached_index},
               {"target_index", best.target_index},
               {"reached_target", best.reached_index >= best.target_index},
               {"max_distance_mm", best.max_distance_mm},
               {"mean_distance_mm", best.mean_distance_mm},
               {"dist", best.dist},
               {"good", best.good}};
  j["objective"] = {{"f", "good * i * exp(-k * dist)"},
                    {"good", "(2/pi) * (pi - arctan(k * (n_links - n_max)))"},
                    {"k", l1.k},
                    {"n_max", l1.n_max},
                    {"max_links", l1.max_links},
                    {"min_length_mm", l1.min_length_mm},
                    {"length_step_mm", l1.length_step_mm},
                    {"length_bits", kLevel1LengthBits},
                    {"progression_steps", l1.follow.progression_steps},
                    {"samples_per_step", l1.follow.samples_per_step},
                    {"joint_limit_deg", l1.follow.joint_limit_deg},
                    {"dist", "sum over progression steps (1/progression_steps of the target's arc each) of the largest "
                             "distance (mm) of the link midpoints and distal joints past the source to the trajectory, "
                             "averaged over samples_per_step placements per step"}};
  j["ga"] = {{"tournament_size", s.tournament_size},
             {"crossover_rate", s.crossover_rate},
             {"bit_flip_rate", s.mutation.bit_flip},
             {"link_count_mutation_rate", s.mutation.integer_change},
             {"link_count_mutation_spread", s.mutation.integer_spread},
             {"elite_count", s.elite_count},
             {"stagnation_generations", s.stagnation_generations},
             {"stagnation_epsilon", s.stagnation_epsilon}};
  const Eigen::Vector3d& a = t.points_mm.front();
  const Eigen::Vector3d& b = t.points_mm[static_cast<std::size_t>(t.target_index)];
  j["trajectory"] = {{"centreline", info.centreline},
                     {"frame", "LPS"},
                     {"points", t.size()},
                     {"target_index", t.target_index},
                     {"target_arc_mm", t.target_arc_mm()},
                     {"source_mm", {a.x(), a.y(), a.z()}},
                     {"target_mm", {b.x(), b.y(), b.z()}}};
  j["init"] = info.init.empty() ? json(nullptr) : json(info.init);
  return j.dump(2) + "\n";
}

}  // namespace endoproto
