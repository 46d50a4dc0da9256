#include "stages/optimise/run_report.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "formats/duct_motion.hpp"

namespace endoproto {

namespace {

// Shortest round-tripping decimal, so that the CSV holds the exact values a test compares.
std::string num(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", x);
  return buffer;
}

using ordered_json = nlohmann::ordered_json;

ordered_json number_or_null(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

// {min, mean, max} of one number of every case (in case order).
nlohmann::ordered_json spread_json(const nlohmann::ordered_json& cases, const char* name) {
  double lo = 0.0, hi = 0.0, sum = 0.0;
  std::size_t n = 0;
  for (const auto& k : cases) {
    if (!k[name].is_number()) continue;  // a figure a case lacks (NaN: null)
    const double v = k[name].get<double>();
    lo = n == 0 ? v : std::min(lo, v);
    hi = n == 0 ? v : std::max(hi, v);
    sum += v;
    ++n;
  }
  if (n == 0) return nullptr;
  return {{"min", lo}, {"mean", sum / double(n)}, {"max", hi}};
}


const char* controller_name(ControllerType t) {
  switch (t) {
    case ControllerType::Passive: return "passive";
    case ControllerType::Follow: return "follow";
    case ControllerType::Agents: return "agents";
  }
  return "passive";
}

// The figures of one candidate as the report writes them (best and reference alike).
ordered_json mechanical_candidate_json(const MechanicalObjective& o, const ChainDesign& d, const MechanicalFigures& f) {
  const MechanicalSettings& s = o.settings();
  const double depth = o.task().target_arc_mm();
  ordered_json j;
  j["f"] = MechanicalObjective::fitness_from_cost(f.cost);
  j["cost"] = f.cost;
  j["n_links"] = d.link_count();
  j["link_lengths_mm"] = d.links.lengths_mm;
  j["total_length_mm"] = chain_length_mm(d);
  j["reached_index"] = number_or_null(f.reached_index);
  j["target_index"] = o.task().trajectory().target_index;
  j["reach_fraction"] = number_or_null(f.reach_fraction);
  j["max_distance_mm"] = number_or_null(f.max_distance_mm);
  j["mean_distance_mm"] = number_or_null(f.mean_distance_mm);
  j["rms_distance_mm"] = number_or_null(f.rms_distance_mm);
  j["diverged"] = f.diverged != 0.0;
  if (f.diverged != 0.0) j["divergence"] = f.divergence;
  // endoproto-simulate's report keys for the run in the duct.
  j["controller"] = controller_name(d.controller.type);
  j["links"] = d.link_count();
  j["contact"] = s.level == 3;
  j["dt_s"] = number_or_null(f.dt_s);
  j["integrator"] = sim::integrator_name(s.duct.integrator);
  j["insertion_speed_mm_per_s"] = d.base.insertion_speed_mm_per_s;
  j["depth_mm"] = depth;
  j["duration_s"] = depth / d.base.insertion_speed_mm_per_s + s.duct.settle_s;
  j["simulated_time_s"] = number_or_null(f.simulated_time_s);
  j["wall_time_s"] = number_or_null(f.eval_wall_time_s);
  j["real_time_factor"] = number_or_null(f.simulated_time_s / f.eval_wall_time_s);
  j["steps"] = number_or_null(f.steps);
  j["reached_depth_mm"] = number_or_null(f.reached_depth_mm);
  j["reached_target"] = f.reached_target == 1.0;
  j["time_to_target_s"] = number_or_null(f.time_to_target_s);
  j["stalled"] = f.stalled == 1.0;
  j["stall_time_s"] = number_or_null(f.stall_time_s);
  j["max_contact_force_N"] = number_or_null(f.max_contact_force_N);
  j["mean_contact_force_N"] = number_or_null(f.mean_contact_force_N);
  j["contact_impulse_Ns"] = number_or_null(f.contact_impulse_Ns);
  j["max_penetration_mm"] = number_or_null(f.max_penetration_mm);
  j["max_self_overlap_mm"] = number_or_null(f.max_self_overlap_mm);
  j["max_centreline_deviation_mm"] = number_or_null(f.max_centreline_deviation_mm);
  j["sma_energy_J"] = number_or_null(f.sma_energy_J);
  if (s.level == 2)
    j["step_order"] = {{"order_deg", s.step_order_deg},
                       {"duration_s", s.step_duration_s},
                       {"dt_s", number_or_null(f.step_dt_s)},
                       {"integrator", sim::integrator_name(s.duct.integrator)},
                       {"response_band", 0.05},
                       {"max_response_time_s", number_or_null(f.step_response_time_s)},
                       {"max_overshoot_deg", number_or_null(f.step_overshoot_deg)},
                       {"max_steady_error_deg", number_or_null(f.step_steady_error_deg)},
                       {"sma_energy_J", number_or_null(f.step_energy_J)}};
  if (s.level == 2)
    j["terms"] = {{"tracking", number_or_null(f.term_tracking)},
                  {"response", number_or_null(f.term_response)},
                  {"overshoot", number_or_null(f.term_overshoot)},
                  {"energy", number_or_null(f.term_energy)}};
  else
    j["terms"] = {{"reach", number_or_null(f.term_reach)},
                  {"mean_force", number_or_null(f.term_mean_force)},
                  {"max_force", number_or_null(f.term_max_force)},
                  {"energy", number_or_null(f.term_energy)}};
  ordered_json p;
  const ChainDesign& b = d;
  p["sma.wire_diameter_mm"] = b.sma.wire_diameter_mm;
  p["sma.coil_diameter_mm"] = b.sma.coil_diameter_mm;
  p["sma.active_coils"] = b.sma.active_coils;
  p["sma.lever_arm_mm"] = b.sma.lever_arm_mm;
  p["joints.stiffness_Nmm_per_rad"] = b.joints.stiffness_Nmm_per_rad;
  p["joints.damping_Nmms_per_rad"] = b.joints.damping_Nmms_per_rad;
  p["controller.kp_W_per_rad"] = b.controller.kp_W_per_rad;
  p["controller.ki_W_per_rad_s"] = b.controller.ki_W_per_rad_s;
  j["parameters"] = p;
  return j;
}

ordered_json term_json(const CostTerm& t) { return {{"weight", t.weight}, {"scale", t.scale}}; }

// The keys every level's report starts with: what the file is, and the run's size and cost.
ordered_json report_header(int level, const GaSettings& s, const GaResult& r, int threads, int ranks) {
  ordered_json j;
  j["format"] = "endoproto-optimise-report";
  j["version"] = 1;
  j["level"] = level;
  j["population"] = s.population;
  j["generations"] = static_cast<int>(r.history.size()) - 1;
  j["generations_requested"] = s.generations;
  j["stopped_on_stagnation"] = r.stopped_on_stagnation;
  j["evaluations"] = r.evaluations;
  j["seed"] = s.seed;
  j["threads"] = threads;
  j["ranks"] = ranks;
  j["wall_time_s"] = r.wall_time_s;
  j["evaluations_per_s"] = r.wall_time_s > 0.0 ? double(r.evaluations) / r.wall_time_s : 0.0;
  j["cpu_time_s"] = r.cpu_time_s;
  return j;
}

// The trajectory the run followed; `grid` (levels 2 and 3) follows the centreline when given.
ordered_json trajectory_json(const Trajectory& t, const std::string& centreline,
                             const std::optional<ordered_json>& grid = std::nullopt) {
  const Eigen::Vector3d& a = t.points_mm.front();
  const Eigen::Vector3d& b = t.points_mm[static_cast<std::size_t>(t.target_index)];
  ordered_json j;
  j["centreline"] = centreline;
  if (grid) j["grid"] = *grid;
  j["frame"] = "LPS";
  j["points"] = t.size();
  j["target_index"] = t.target_index;
  j["target_arc_mm"] = t.target_arc_mm();
  j["source_mm"] = {a.x(), a.y(), a.z()};
  j["target_mm"] = {b.x(), b.y(), b.z()};
  return j;
}

// The mechanical objective's settings, and the search's, as the reports write them.
ordered_json mechanical_objective_json(const MechanicalObjective& o) {
  const MechanicalSettings& ms = o.settings();
  const MechanicalWeights& w = ms.weights;
  ordered_json obj;
  obj["f"] = "1 / (1 + cost)";
  if (ms.level == 2) {
    obj["cost"] =
        "tracking.weight * rms_distance_mm / tracking.scale + response.weight * max_response_time_s / response.scale "
        "+ overshoot.weight * max_overshoot_deg / overshoot.scale + energy.weight * (step + follow sma_energy_J) / "
        "energy.scale";
    obj["weights"] = {{"tracking", term_json(w.tracking)},
                      {"response", term_json(w.response)},
                      {"overshoot", term_json(w.overshoot)},
                      {"energy", term_json(w.energy2)}};
    obj["step_order_deg"] = ms.step_order_deg;
    obj["step_duration_s"] = ms.step_duration_s;
  } else {
    obj["cost"] =
        "reach.weight * (1 - reach_fraction) / reach.scale + mean_force.weight * mean_contact_force_N / "
        "mean_force.scale + max_force.weight * max_contact_force_N / max_force.scale + energy.weight * sma_energy_J / "
        "energy.scale";
    obj["weights"] = {{"reach", term_json(w.reach)},
                      {"mean_force", term_json(w.mean_force)},
                      {"max_force", term_json(w.max_force)},
                      {"energy", term_json(w.energy3)}};
  }
  obj["diverged_cost"] = ms.diverged_cost;
  obj["settle_s"] = ms.duct.settle_s;
  obj["sample_period_s"] = ms.duct.sample_period_s;
  obj["integrator"] = sim::integrator_name(ms.duct.integrator);
  obj["dt_s"] = ms.duct.dt_s > 0.0 ? ordered_json(ms.duct.dt_s) : ordered_json("stable_time_step");
  ordered_json genes = ordered_json::array();
  for (const RealGeneSpec& g : o.layout().reals)
    genes.push_back({{"name", g.name}, {"unit", g.unit}, {"min", g.min}, {"max", g.max}});
  obj["genes"] = genes;
  obj["lengths_table_size"] = o.table().size();
  return obj;
}

ordered_json mechanical_ga_json(const GaSettings& s) {
  return {{"tournament_size", s.tournament_size},
             {"crossover_rate", s.crossover_rate},
             {"real_mutation_rate", s.mutation.real_change},
             {"real_mutation_sigma_fraction", s.mutation.real_sigma_fraction},
             {"lengths_mutation_rate", s.mutation.integer_change},
             {"lengths_mutation_spread", s.mutation.integer_spread},
             {"elite_count", s.elite_count},
             {"stagnation_generations", s.stagnation_generations},
             {"stagnation_epsilon", s.stagnation_epsilon}};
}

// A task's trajectory with its grid and, in a moving duct, its motion.
ordered_json mechanical_trajectory_json(const MechanicalTask& task, const std::string& centreline,
                                        const std::string& grid, const std::string& motion_file) {
  ordered_json j = trajectory_json(task.trajectory(), centreline, grid.empty() ? ordered_json(nullptr) : ordered_json(grid));
  j["duct_motion"] = task.motion() ? ordered_json::parse(duct_motion_json_text(*task.motion())) : ordered_json(nullptr);
  j["duct_motion_file"] = motion_file.empty() ? ordered_json(nullptr) : ordered_json(motion_file);
  return j;
}

}  // namespace

ChainDesign mechanical_best_design(const MechanicalObjective& objective, const Genome& best,
                                   const MechanicalFigures& f, std::uint64_t seed) {
  ChainDesign d = objective.decode(best);
  const int level = objective.settings().level;
  d.name = "optimised-level" + std::to_string(level);
  std::ostringstream s;
  s.precision(6);
  s << "Level-" << level << " (" << (level == 2 ? "degraded mechanical, no contact" : "full mechanical, with contact")
    << ") genetic optimisation, seed " << seed << ": " << d.link_count() << " links (level 1's lengths), cost "
    << f.cost << ", f = " << MechanicalObjective::fitness_from_cost(f.cost)
    << "; SMA springs, lever arm, sheath and servo gains optimised, every other field from the base design"
    << (objective.base_design().name.empty() ? "" : " '" + objective.base_design().name + "'") << ".";
  d.description = s.str();
  return d;
}

std::string mechanical_report_json_text(const MechanicalRunInfo& info) {
  const MechanicalObjective& o = *info.objective;
  const GaSettings& s = *info.settings;
  const GaResult& r = *info.result;
  const MechanicalFigures best = MechanicalFigures::unpack(r.best.evaluation.figures);
  const ChainDesign best_design = o.decode(r.best.genome);
  const ChainDesign ref_design = o.decode(info.reference_genome);
  ordered_json j = report_header(o.settings().level, s, r, info.threads, info.ranks);
  j["best"] = mechanical_candidate_json(o, best_design, best);
  j["reference"] = mechanical_candidate_json(o, ref_design, info.reference);
  j["reference"]["what"] = "level 1's best link lengths with the base design's actuator and joint parameters";
  const double cb = best.cost, cr = info.reference.cost;
  const double fb = MechanicalObjective::fitness_from_cost(cb), fr = MechanicalObjective::fitness_from_cost(cr);
  j["improvement"] = {{"cost_reference", cr},
                      {"cost_best", cb},
                      {"cost_reduction", cr > 0.0 ? 1.0 - cb / cr : 0.0},
                      {"f_reference", fr},
                      {"f_best", fb},
                      {"f_ratio", fb / fr}};
  j["objective"] = mechanical_objective_json(o);
  j["ga"] = mechanical_ga_json(s);
  j["trajectory"] = mechanical_trajectory_json(o.task(), info.centreline, info.grid, info.duct_motion);
  j["init"] = info.init.empty() ? ordered_json(nullptr) : ordered_json(info.init);
  return j.dump(2) + "\n";
}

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

namespace {

// A level-1 candidate's figures, as the report's "best" and a cohort's cases carry them.
ordered_json level1_figures_json(const Level1Figures& best) {
  return {{"f", best.f},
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
}

// The level-1 objective's and the search's settings.
void level1_settings_json(ordered_json& j, const Level1Settings& l1, const GaSettings& s) {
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
}

}  // namespace

std::string level1_report_json_text(const Level1RunInfo& info) {
  const Level1Objective& o = *info.objective;
  const GaSettings& s = *info.settings;
  const GaResult& r = *info.result;
  const Level1Figures best = o.figures(r.best.genome, r.best.evaluation);
  const Trajectory& t = o.follower().trajectory();
  using json = nlohmann::ordered_json;
  json j = report_header(1, s, r, info.threads, info.ranks);
  j["best"] = level1_figures_json(best);
  level1_settings_json(j, o.settings(), s);
  j["trajectory"] = trajectory_json(t, info.centreline);
  j["init"] = info.init.empty() ? json(nullptr) : json(info.init);
  return j.dump(2) + "\n";
}

std::string cohort_level1_report_json_text(const CohortRunInfo& info) {
  const CohortLevel1Objective& o = *info.objective;
  const GaSettings& s = *info.settings;
  const GaResult& r = *info.result;
  using json = nlohmann::ordered_json;
  json j = report_header(1, s, r, info.threads, info.ranks);
  j["aggregate"] = o.aggregate() == CohortAggregate::Worst ? "worst" : "mean";
  j["cases_file"] = info.cases_file;
  // The best design's figures on each case, and their spread over the cases.
  std::vector<Level1Figures> per_case;
  for (int c = 0; c < o.case_count(); ++c)
    per_case.push_back(o.case_objective(c).figures(r.best.genome, o.case_evaluation(r.best.evaluation, c)));
  const Level1Figures& first = per_case.front();
  j["best"] = {{"score", r.best.evaluation.fitness},
               {"n_links", first.n_links},
               {"link_lengths_mm", first.link_lengths_mm},
               {"total_length_mm", first.total_length_mm},
               {"reached_every_target", std::all_of(per_case.begin(), per_case.end(), [](const Level1Figures& f) {
                  return f.reached_index >= f.target_index;
                })}};
  json cases = json::array();
  for (int c = 0; c < o.case_count(); ++c) {
    json k = {{"name", o.case_name(c)}, {"score", CohortLevel1Objective::case_score(o.case_objective(c), per_case[c].f)}};
    k.update(level1_figures_json(per_case[c]));
    k.erase("link_lengths_mm");
    k.erase("n_links");
    k.erase("total_length_mm");
    k["trajectory"] = trajectory_json(o.case_objective(c).follower().trajectory(), info.centrelines[c]);
    cases.push_back(k);
  }
  j["cases"] = cases;
  json spread;
  for (const char* name : {"score", "f", "reached_index", "max_distance_mm", "mean_distance_mm", "dist"})
    spread[name] = spread_json(cases, name);
  j["spread"] = spread;
  level1_settings_json(j, o.case_objective(0).settings(), s);
  j["init"] = info.init.empty() ? json(nullptr) : json(info.init);
  return j.dump(2) + "\n";
}

}  // namespace endoproto

namespace endoproto {

std::string cohort_mechanical_report_json_text(const CohortMechanicalRunInfo& info) {
  const CohortMechanicalObjective& o = *info.objective;
  const GaSettings& s = *info.settings;
  const GaResult& r = *info.result;
  const MechanicalObjective& first = o.case_objective(0);
  const ChainDesign design = first.decode(r.best.genome);
  ordered_json j = report_header(first.settings().level, s, r, info.threads, info.ranks);
  j["aggregate"] = o.aggregate() == CohortAggregate::Worst ? "worst" : "mean";
  j["cases_file"] = info.cases_file;
  ordered_json cases = ordered_json::array();
  bool every = true;
  for (int c = 0; c < o.case_count(); ++c) {
    const MechanicalObjective& co = o.case_objective(c);
    const MechanicalFigures f = MechanicalFigures::unpack(o.case_evaluation(r.best.evaluation, c).figures);
    every = every && f.reached_target == 1.0;
    ordered_json k = {{"name", o.case_name(c)}, {"score", MechanicalObjective::fitness_from_cost(f.cost)}};
    k.update(mechanical_candidate_json(co, design, f));
    for (const char* shared : {"n_links", "link_lengths_mm", "total_length_mm", "parameters", "links"}) k.erase(shared);
    k["reference_cost"] = info.reference[static_cast<std::size_t>(c)].cost;
    k["trajectory"] = mechanical_trajectory_json(co.task(), info.centrelines[static_cast<std::size_t>(c)],
                                                 info.grids[static_cast<std::size_t>(c)],
                                                 info.duct_motions[static_cast<std::size_t>(c)]);
    cases.push_back(k);
  }
  const ordered_json candidate = mechanical_candidate_json(first, design, MechanicalFigures::unpack(
                                                                              o.case_evaluation(r.best.evaluation, 0).figures));
  j["best"] = {{"score", r.best.evaluation.fitness},
               {"n_links", design.link_count()},
               {"link_lengths_mm", design.links.lengths_mm},
               {"total_length_mm", chain_length_mm(design)},
               {"parameters", candidate["parameters"]},
               {"reached_every_target", every}};
  j["cases"] = cases;
  ordered_json spread;
  for (const char* name : {"score", "cost", "reach_fraction", "max_distance_mm", "max_contact_force_N",
                           "mean_contact_force_N", "sma_energy_J"})
    spread[name] = spread_json(cases, name);
  j["spread"] = spread;
  j["objective"] = mechanical_objective_json(first);
  j["ga"] = mechanical_ga_json(s);
  j["init"] = info.init.empty() ? ordered_json(nullptr) : ordered_json(info.init);
  return j.dump(2) + "\n";
}

}  // namespace endoproto
