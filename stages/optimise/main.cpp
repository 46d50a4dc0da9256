// endoproto-optimise --level 1|2|3 --centreline CL [--grid GRID] [--init ...] --out BEST.json:
// the paper's genetic optimisation of an endoscope for one inspection task, in three levels:
// 1 geometric (link lengths, stages/optimise/level1_objective.hpp), 2 degraded mechanical and
// 3 full mechanical (actuator and joint parameters through the simulator,
// stages/optimise/mechanical_objective.hpp). Follows stages/common/cli_main.hpp: usage errors
// exit 2; bad input and failures one line on stderr and exit 1, before any evaluation, with no
// output file written. The search itself runs within the memory budget, with checkpoints and
// over MPI ranks when a launcher starts the program (stages/optimise/run_control.hpp).
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/duct_motion.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "stages/common/available_cpus.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/memory_limit.hpp"
#include "stages/common/points_arg.hpp"
#include "stages/common/triple.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/mechanical_genes.hpp"
#include "stages/optimise/mechanical_objective.hpp"
#include "stages/optimise/mechanical_population.hpp"
#include "stages/optimise/population_file.hpp"
#include "stages/optimise/checkpoint_file.hpp"
#include "stages/optimise/cohort_cases.hpp"
#include "stages/optimise/cohort_objective.hpp"
#include "stages/optimise/run_control.hpp"
#include "stages/optimise/run_report.hpp"
#include "stages/optimise/trajectory.hpp"

namespace {

namespace fs = std::filesystem;

// An output's folder must exist before the run starts: a run is not wasted on a typo.
void check_output(const std::string& path, const std::string& option) {
  if (path.empty()) return;
  const fs::path parent = fs::absolute(path).parent_path();
  if (!fs::is_directory(parent))
    throw std::invalid_argument(option + ": folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(path)) throw std::invalid_argument(option + ": '" + path + "' is a folder");
}

// Library settings errors name the setting ("elite_count: ..."); on the command line the user
// knows it by its option, and an illegal value is a usage error (exit 2). Other errors (the
// trajectory's, say) are thrown on as they are.
[[noreturn]] void throw_as_option_error(const std::invalid_argument& e) {
  static const std::pair<const char*, const char*> kOptions[] = {
      {"population", "--population"},       {"generations", "--generations"},
      {"tournament_size", "--tournament"},  {"crossover_rate", "--crossover-rate"},
      {"mutation.bit_flip", "--bit-flip"},  {"mutation.integer_change", "--count-mutation"},
      {"mutation.real_change", "--real-mutation"},
      {"elite_count", "--elite"},           {"stagnation_generations", "--stagnation"},
      {"stagnation_epsilon", "--stagnation-eps"}, {"max_links", "--max-links"},
      {"k", "--k"},                         {"n_max", "--n-max"},
      {"progression_steps", "--progression-steps"}, {"samples_per_step", "--samples-per-step"},
      {"joint_limit_deg", "--init: joints.limit_deg"}, {"step_duration_s", "--step-duration"},
      {"settle_s", "--settle"},             {"base.insertion_speed_mm_per_s", "--insertion-speed"}};
  const std::string what = e.what();
  const std::string field = what.substr(0, what.find(':'));
  for (const auto& [name, option] : kOptions)
    if (field == name) throw endoproto::cli::UsageError(option + what.substr(field.size()));
  throw e;
}

// --cases at level 1: every case's trajectory and objective, the search, the outputs.
struct CohortRun {
  std::string cases_path;
  endoproto::CohortAggregate aggregate;
  std::string init_path, out_path, history_path, report_path;
};

int run_cohort_level1(const CohortRun& run, const endoproto::GaSettings& ga, endoproto::Level1Settings l1,
                      endoproto::RunControl& control, endoproto::MpiRun* mpi, const endoproto::cli::CommonFlags& common) {
  const std::vector<endoproto::CohortCase> cases = endoproto::read_cohort_cases(run.cases_path);
  endoproto::OptimiseInit init = run.init_path.empty() ? endoproto::OptimiseInit{} : endoproto::read_optimise_init(run.init_path);
  if (run.init_path.empty()) init.base_design = endoproto::default_base_design();
  l1.follow.joint_limit_deg = init.base_design.joints.limit_deg;
  std::vector<std::pair<std::string, std::string>> key = {{"cases", endoproto::file_digest(run.cases_path)},
                                                          {"init", endoproto::file_digest(run.init_path)}};
  std::vector<std::unique_ptr<endoproto::Level1Objective>> objectives;
  std::vector<std::string> names, centrelines;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const endoproto::CohortCase& c = cases[i];
    if (!c.grid.empty())
      endoproto::fail(run.cases_path, "cases[" + std::to_string(i) + "].grid", "level 1 is geometric and takes no grid");
    if (!c.duct_motion.empty())
      endoproto::fail(run.cases_path, "cases[" + std::to_string(i) + "].duct_motion",
                      "level 1 is geometric and takes no duct motion");
    endoproto::CentrelineReadOptions ro;
    ro.file_frame = *endoproto::parse_frame(c.frame);
    const endoproto::Centreline centreline = endoproto::read_centreline(c.centreline, ro);
    try {
      objectives.push_back(std::make_unique<endoproto::Level1Objective>(
          endoproto::make_trajectory(centreline, c.target, c.centreline.string()), l1));
    } catch (const std::invalid_argument& e) {
      throw_as_option_error(e);
    }
    names.push_back(c.name);
    centrelines.push_back(c.centreline.string());
    key.push_back({"case " + c.name, endoproto::file_digest(c.centreline.string())});
  }
  endoproto::CohortLevel1Objective objective(std::move(objectives), names, run.aggregate);
  // The figures grow with the cases: the estimate counts them.
  endoproto::check_memory(objective.layout(), static_cast<int>(objective.figure_names().size()), ga, control,
                          objective.units());
  const std::vector<endoproto::Genome> initial =
      endoproto::initial_genomes(init, objective.case_objective(0), ga.population);
  char l1_text[200];
  std::snprintf(l1_text, sizeof l1_text, "max_links=%d k=%.17g n_max=%.17g steps=%d samples=%d aggregate=%s",
                l1.max_links, l1.k, l1.n_max, l1.follow.progression_steps, l1.follow.samples_per_step,
                run.aggregate == endoproto::CohortAggregate::Worst ? "worst" : "mean");
  key.push_back({"level1", l1_text});
  control.key = endoproto::run_key(1, ga, key);
  endoproto::cli::StepProgress bar("optimise", common);
  bar("generation", 0.0);
  int worker_exit = 0;
  const std::optional<endoproto::GaResult> result = endoproto::run_controlled(
      objective, ga, initial,
      [&](const endoproto::GenerationRecord& r) { bar("generation", double(r.generation) / double(ga.generations)); },
      control, &worker_exit);
  if (!result) return worker_exit;

  const endoproto::Level1Figures first =
      objective.case_objective(0).figures(result->best.genome, objective.case_evaluation(result->best.evaluation, 0));
  endoproto::write_chain_design(run.out_path, endoproto::level1_best_design(init.base_design, first, ga.seed));
  if (!run.history_path.empty())
    endoproto::write_file_atomic(run.history_path, endoproto::history_csv_text(result->history));
  if (!run.report_path.empty()) {
    endoproto::CohortRunInfo info{&objective, &ga, &*result, result->threads, endoproto::run_ranks(control),
                                  run.cases_path, centrelines, run.init_path};
    endoproto::write_file_atomic(run.report_path, endoproto::cohort_level1_report_json_text(info));
  }
  if (mpi) mpi->finish(0);
  std::printf("best over %d cases (%s): %d links, %.0f mm, score = %.6g; %ld evaluations in %.3f s\n",
              objective.case_count(), run.aggregate == endoproto::CohortAggregate::Worst ? "worst" : "mean",
              first.n_links, first.total_length_mm, result->best.evaluation.fitness, result->evaluations,
              result->wall_time_s);
  return 0;
}


// The mechanical levels' options beyond the search's.
struct MechanicalOptions {
  std::optional<double> insertion_speed, step_duration, settle, dt;
  std::string duct_motion;  // --duct-motion, level 3; empty: a still duct
};

endoproto::MechanicalSettings mechanical_settings(int level, const MechanicalOptions& m) {
  endoproto::MechanicalSettings ms = endoproto::default_mechanical_settings(level);
  if (m.step_duration) ms.step_duration_s = *m.step_duration;
  if (m.settle) ms.duct.settle_s = *m.settle;
  if (m.dt) ms.duct.dt_s = *m.dt;
  return ms;
}

// The run key's entries of the mechanical options (the motion by mechanical_motion_digest).
std::vector<std::pair<std::string, std::string>> mechanical_key(const MechanicalOptions& m, const std::string& motion) {
  const auto optional_text = [](const std::optional<double>& v) { return v ? std::to_string(*v) : "-"; };
  return {{"insertion_speed", optional_text(m.insertion_speed)}, {"step_duration", optional_text(m.step_duration)},
          {"settle", optional_text(m.settle)}, {"dt", optional_text(m.dt)}, {"duct_motion", motion}};
}

// A motion's identity in the run key (a checkpoint and the ranks' handshake): the digests of its
// file and of its grids, whatever their paths.
std::string motion_digest(const std::filesystem::path& path, const endoproto::DuctMotion* motion) {
  if (path.empty()) return "-";
  std::string d = endoproto::file_digest(path);
  if (motion && motion->grid_sequence)
    for (const auto& p : motion->grid_sequence->paths) d += "," + endoproto::file_digest(p);
  return d;
}

constexpr double kMiB = 1024.0 * 1024.0;

// What a grid holds in memory, MiB (float32 voxels); a pulsation adds its local-radius grid.
double grid_mb(const endoproto::DistanceGrid& g, const endoproto::DuctMotion* motion) {
  const double voxels = double(g.distance_mm.size()) * (motion && motion->pulsation ? 2.0 : 1.0);
  return 4.0 * voxels / kMiB;
}

// What a motion holds, MiB: a grid sequence's frames and their envelope.
double motion_mb(const endoproto::DuctMotion& motion) {
  if (!motion.grid_sequence) return 0.0;
  double voxels = 0.0;
  for (const auto& f : motion.grid_sequence->grids) voxels += double(f.distance_mm.size());
  voxels += double(motion.grid_sequence->grids.front().distance_mm.size());
  return 4.0 * voxels / kMiB;
}

// Read limits for the next grid of a run that already holds held_mb beyond the program's base:
// what is left of the memory budget, at the program's bytes per grid voxel.
endoproto::ReadLimits grid_limits(double base_mb, double held_mb) {
  endoproto::ReadLimits limits = endoproto::default_limits();
  const double budget = double(endoproto::cli::memory_budget_mb());
  const double room = std::max(0.0, budget - base_mb - held_mb) * kMiB;
  const auto voxels = static_cast<std::int64_t>(room / endoproto::cli::memory_model("endoproto-optimise").bytes_per_voxel);
  if (voxels < limits.max_voxels) {
    limits.max_voxels = std::max<std::int64_t>(1, voxels);
    char origin[200];
    std::snprintf(origin, sizeof origin,
                  "the grids read so far hold %.0f MiB of the memory budget of %.0f MiB (--max-memory-mb or "
                  "ENDOPROTO_MAX_MEMORY_MB)", held_mb, budget);
    limits.max_voxels_origin = origin;
  }
  return limits;
}

// What the runs of a mechanical level hold while they are under way, MiB: per evaluating
// thread a simulation (about 1 MiB: the model, its contact caches and solver) and the sampled
// trajectory of the longest run with the tracking's joint points (about 16 doubles a link and
// sample).
double mechanical_runs_mb(const endoproto::ChainDesign& base, double duration_s, double sample_period_s, int threads) {
  const double samples = duration_s / sample_period_s + 2.0;
  const double per_thread = 1.0 * kMiB + 128.0 * double(base.link_count() + 1) * samples;
  return double(threads > 0 ? threads : endoproto::available_cpus()) * per_thread / kMiB;
}

// --cases at levels 2 and 3: every case's task (its trajectory, at level 3 its grid and motion),
// the objective over them, the search, the outputs.
int run_cohort_mechanical(int level, const CohortRun& run, const endoproto::GaSettings& ga, const MechanicalOptions& mo,
                          endoproto::RunControl& control, endoproto::MpiRun* mpi,
                          const endoproto::cli::CommonFlags& common) {
  const std::vector<endoproto::CohortCase> cases = endoproto::read_cohort_cases(run.cases_path);
  endoproto::OptimiseInit init = endoproto::read_optimise_init(run.init_path);
  if (mo.insertion_speed) init.base_design.base.insertion_speed_mm_per_s = *mo.insertion_speed;
  std::vector<std::pair<std::string, std::string>> key = {{"cases", endoproto::file_digest(run.cases_path)},
                                                          {"init", endoproto::file_digest(run.init_path)}};
  std::vector<endoproto::Centreline> centrelines;
  std::vector<endoproto::Trajectory> trajectories;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const endoproto::CohortCase& c = cases[i];
    const std::string at = "cases[" + std::to_string(i) + "]";
    // Level 2 simulates without contact: the cases' grids and motions wait for level 3.
    if (level == 3 && c.grid.empty())
      endoproto::fail(run.cases_path, at + ".grid", "missing: level 3 simulates contact against the case's duct");
    endoproto::CentrelineReadOptions ro;
    ro.file_frame = *endoproto::parse_frame(c.frame);
    centrelines.push_back(endoproto::read_centreline(c.centreline, ro));
    trajectories.push_back(endoproto::make_trajectory(centrelines.back(), c.target, c.centreline.string()));
  }
  const int figures = static_cast<int>(cases.size() * (1 + endoproto::MechanicalFigures::names().size()));
  endoproto::check_memory(endoproto::mechanical_layout(1), figures, ga, control, static_cast<int>(cases.size()));
  const endoproto::MechanicalStart start =
      endoproto::mechanical_start(init, level, trajectories.front(), ga.population, ga.seed);
  const endoproto::MechanicalSettings ms = mechanical_settings(level, mo);
  const double speed = start.base.base.insertion_speed_mm_per_s;

  // Each case's grid and motion, counted against the budget as they are read; then its task.
  std::optional<endoproto::DuctMotion> shared_motion;
  if (!mo.duct_motion.empty()) shared_motion = endoproto::read_duct_motion(mo.duct_motion);
  double held_mb = shared_motion ? motion_mb(*shared_motion) : 0.0;
  std::vector<std::unique_ptr<endoproto::DistanceGrid>> grids;
  std::vector<std::unique_ptr<endoproto::MechanicalTask>> tasks;
  std::vector<std::unique_ptr<endoproto::MechanicalObjective>> objectives;
  std::vector<std::string> names, grid_paths, motion_paths;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const endoproto::CohortCase& c = cases[i];
    const std::string at = "cases[" + std::to_string(i) + "]";
    const std::string motion_path = !c.duct_motion.empty() ? c.duct_motion.string() : mo.duct_motion;
    std::optional<endoproto::DuctMotion> motion;
    if (level == 3 && !c.duct_motion.empty()) motion = endoproto::read_duct_motion(c.duct_motion);
    else if (level == 3 && shared_motion) motion = *shared_motion;
    std::unique_ptr<endoproto::DistanceGrid> grid;
    if (level == 3) {
      grid = std::make_unique<endoproto::DistanceGrid>(
          endoproto::read_distance_grid(c.grid, grid_limits(control.base_mb, held_mb)));
      held_mb += grid_mb(*grid, motion ? &*motion : nullptr) + (motion ? motion_mb(*motion) : 0.0);
    }
    key.push_back({"case " + c.name, endoproto::file_digest(c.centreline) + " grid " + endoproto::file_digest(c.grid) +
                                         " motion " + motion_digest(motion_path, motion ? &*motion : nullptr)});
    // A case whose duct the inputs do not describe: one line naming the case.
    try {
      auto task = std::make_unique<endoproto::MechanicalTask>(std::move(trajectories[i]), grid.get(), c.grid.string());
      if (motion)
        task->set_motion(std::move(*motion), centrelines[i], 0.5 * start.base.links.diameter_mm,
                         task->target_arc_mm() / speed + ms.duct.settle_s);
      tasks.push_back(std::move(task));
    } catch (const endoproto::FormatError& e) {
      endoproto::fail(run.cases_path, at, "case '" + c.name + "': " + e.what());
    }
    try {
      objectives.push_back(std::make_unique<endoproto::MechanicalObjective>(start.base, start.table, *tasks.back(), ms));
    } catch (const std::invalid_argument& e) {
      throw_as_option_error(e);
    }
    grids.push_back(std::move(grid));
    names.push_back(c.name);
    grid_paths.push_back(c.grid.string());
    motion_paths.push_back(level == 3 ? motion_path : "");
  }
  control.base_mb += held_mb + mechanical_runs_mb(start.base, tasks.front()->target_arc_mm() / speed + ms.duct.settle_s,
                                                  ms.duct.sample_period_s, ga.threads);
  endoproto::CohortMechanicalObjective objective(std::move(objectives), names, run.aggregate);
  for (const auto& [name, value] : mechanical_key(mo, motion_digest(mo.duct_motion, shared_motion ? &*shared_motion : nullptr)))
    key.push_back({name, value});
  key.push_back({"aggregate", run.aggregate == endoproto::CohortAggregate::Worst ? "worst" : "mean"});
  control.key = endoproto::run_key(level, ga, key);
  endoproto::cli::StepProgress bar("optimise", common);
  bar("generation", 0.0);
  int worker_exit = 0;
  const std::optional<endoproto::GaResult> result = endoproto::run_controlled(
      objective, ga, start.initial,
      [&](const endoproto::GenerationRecord& r) { bar("generation", double(r.generation) / double(ga.generations)); },
      control, &worker_exit);
  if (!result) return worker_exit;

  // The reference (level 1's lengths, the base design's parameters) on every case, for the report.
  std::vector<endoproto::MechanicalFigures> reference;
  for (int c = 0; c < objective.case_count(); ++c)
    reference.push_back(objective.case_objective(c).evaluate_design(objective.case_objective(c).decode(start.reference)));
  const endoproto::MechanicalObjective& first = objective.case_objective(0);
  const endoproto::MechanicalFigures first_best =
      endoproto::MechanicalFigures::unpack(objective.case_evaluation(result->best.evaluation, 0).figures);
  endoproto::write_chain_design(run.out_path, endoproto::mechanical_best_design(first, result->best.genome, first_best, ga.seed));
  if (!run.history_path.empty())
    endoproto::write_file_atomic(run.history_path, endoproto::history_csv_text(result->history));
  if (!run.report_path.empty()) {
    endoproto::CohortMechanicalRunInfo info;
    info.objective = &objective;
    info.settings = &ga;
    info.result = &*result;
    info.threads = result->threads;
    info.ranks = endoproto::run_ranks(control);
    info.cases_file = run.cases_path;
    for (const auto& c : cases) info.centrelines.push_back(c.centreline.string());
    info.grids = grid_paths;
    info.duct_motions = motion_paths;
    info.init = run.init_path;
    info.reference = reference;
    endoproto::write_file_atomic(run.report_path, endoproto::cohort_mechanical_report_json_text(info));
  }
  if (mpi) mpi->finish(0);
  std::printf("best over %d cases (%s): %d links, score = %.6g; %ld evaluations in %.1f s (CPU %.1f s)\n",
              objective.case_count(), run.aggregate == endoproto::CohortAggregate::Worst ? "worst" : "mean",
              static_cast<int>(first_best.n_links), result->best.evaluation.fitness, result->evaluations,
              result->wall_time_s, result->cpu_time_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Genetic optimisation of an articulated endoscope for an inspection task (Dumont, Kuhl, Bidaud, ISR 2002), in "
      "three levels. 1 geometric: link lengths 4-18 mm by 2 mm and the link count, scored by "
      "f = good * i * exp(-k dist) as the chain is pushed kinematically along the centreline from its source to "
      "the target. 2 degraded mechanical (--init: level 1's --population-out): SMA springs, lever arm, sheath and "
      "servo gains tuned on the Figure 4 step experiment and a follow run without contact. 3 full mechanical "
      "(--init: level 2's --population-out, --grid): the same genes on a run with contact against the duct. Points "
      "on the command line are LPS mm.",
      "endoproto-optimise"};
  int level = 1;
  std::string centreline_path, frame = "lps", target_text, init_path, grid_path;
  std::string out_path, history_path, population_path, report_path, cases_path, aggregate = "mean";
  std::optional<int> target_branch;
  MechanicalOptions mo;
  std::optional<double>& insertion_speed = mo.insertion_speed;
  std::optional<double>& step_duration = mo.step_duration;
  std::optional<double>& settle = mo.settle;
  std::optional<double>& dt = mo.dt;
  endoproto::TrajectoryTarget target;
  endoproto::GaSettings ga;
  endoproto::Level1Settings l1;
  long long seed = 1;
  app.add_option("--level", level, "Optimisation level: 1 geometric, 2 degraded mechanical, 3 full mechanical")
      ->required();
  auto* cl_opt = app.add_option("--centreline", centreline_path, "Centreline (.vtp .csv .json); required without --cases");
  app.add_option("--frame", frame, "Frame of a .vtp centreline without a SPACE tag (VMTK files: ras)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  auto* tb = app.add_option("--target-branch", target_branch,
                            "Target: the end of this branch (index); default: the end farthest from the source");
  auto* tp = app.add_option("--target", target_text, std::string("Target: the centreline point nearest this point, ") +
                                                               endoproto::cli::kPointForms);
  tb->excludes(tp);
  auto* cases_opt = app.add_option(
      "--cases", cases_path,
      "Score each design over several ducts (JSON {\"cases\": [{name, centreline, frame, target [x, y, z] LPS "
      "mm | target_branch, target_tolerance_mm, grid (level 3), duct_motion (level 3)}]}, paths relative to the file), "
      "instead of --centreline, its target and --grid; each (design, case) pair is a unit of work");
  app.add_option("--aggregate", aggregate,
                 "With --cases: a design's fitness is the mean or the worst (it must serve every case) of the cases' scores "
                 "(level 1: f / the target's trajectory index; levels 2, 3: f = 1 / (1 + cost))")
      ->check(CLI::IsMember({"mean", "worst"}))
      ->capture_default_str();
  app.add_option("--target-tolerance", target.max_point_offset_mm,
                 "A --target farther than this from the centreline is refused (mm)")
      ->capture_default_str();
  auto* grid_opt = app.add_option("--grid", grid_path, "Signed distance grid of the duct (.nrrd .mha, LPS mm): level 3");
  app.add_option("--duct-motion", mo.duct_motion,
                 "Level 3: every run in a moving duct (endoproto-duct-motion JSON, as endoproto-simulate --duct-motion: "
                 "breathing mm and s, pulsation fraction and s, grid sequence s); with --cases, the motion of the cases "
                 "without their own duct_motion");
  app.add_option("--init", init_path,
                 "Level 1: a base design (ChainDesign JSON: its lengths seed the population, its other fields are "
                 "kept) or a level-1 population. Level 2 (required): level 1's --population-out, or a design. Level 3 "
                 "(required): level 2's --population-out, or a design");
  auto* pop_opt = app.add_option("--population", ga.population,
                                 "Individuals per generation (default 40 at level 1, 16 at level 2, 12 at level 3)");
  auto* gen_opt = app.add_option("--generations", ga.generations,
                                 "Generations after the initial population (default 80 at level 1, 10 at level 2, 8 "
                                 "at level 3)");
  app.add_option("--seed", seed, "Random seed (results are identical for any --threads)")->capture_default_str();
  app.add_option("--threads", ga.threads, "Evaluation threads of this process (0: every CPU it may run on; under MPI, per rank)")->capture_default_str();
  app.add_option("--out", out_path, "Best design (ChainDesign JSON, for endoproto-simulate)")->required();
  app.add_option("--history", history_path, "Per-generation history (CSV)");
  app.add_option("--population-out", population_path, "Last population (JSON), to continue or to start the next level");
  app.add_option("--report", report_path, "Report (JSON)");
  endoproto::RunControl control;
  app.add_option("--checkpoint", control.checkpoint_path,
                 "Write the search's state here after each generation (binary, atomically), for --resume");
  app.add_option("--resume", control.resume_path,
                 "Continue the search from this --checkpoint file (same settings and inputs; --generations may be "
                 "larger): the outputs are the uninterrupted run's");
  app.add_option("--max-links", l1.max_links, "Level 1: largest link count the genome expresses")->capture_default_str();
  app.add_option("--k", l1.k, "Level 1: k of f = good * i * exp(-k dist) and of good")->capture_default_str();
  app.add_option("--n-max", l1.n_max, "Level 1: link count at which good = 2")->capture_default_str();
  app.add_option("--progression-steps", l1.follow.progression_steps,
                 "Level 1: steps of the sum dist from the source to the target (each 1/N of the target's arc)")
      ->capture_default_str();
  app.add_option("--samples-per-step", l1.follow.samples_per_step, "Level 1: chain placements per progression step")
      ->capture_default_str();
  app.add_option("--insertion-speed", insertion_speed,
                 "Levels 2, 3: insertion speed of every candidate, mm/s, written into the best design (default: the "
                 "base design's)");
  app.add_option("--step-duration", step_duration, "Level 2: duration of the step experiment, s (default 1.5)");
  app.add_option("--settle", settle,
                 "Levels 2, 3: simulated time allowed beyond target arc / insertion speed, s (default 0.5)");
  app.add_option("--dt", dt,
                 "Levels 2, 3: time step of the runs in the duct, s (default: level 2 the stable step, level 3 3e-5; "
                 "both semi-implicit); never above the stable step without contact");
  app.add_option("--tournament", ga.tournament_size, "Tournament size of the selection")->capture_default_str();
  app.add_option("--crossover-rate", ga.crossover_rate, "Probability that a child is a crossover")
      ->capture_default_str();
  app.add_option("--bit-flip", ga.mutation.bit_flip, "Mutation: probability of each bit flip")->capture_default_str();
  app.add_option("--count-mutation", ga.mutation.integer_change,
                 "Mutation: probability that the link count (level 1) or the lengths index (levels 2, 3) moves")
      ->capture_default_str();
  app.add_option("--real-mutation", ga.mutation.real_change,
                 "Mutation: probability that each actuator or joint parameter moves (levels 2, 3)")
      ->capture_default_str();
  app.add_option("--elite", ga.elite_count, "Best individuals kept unchanged each generation")->capture_default_str();
  app.add_option("--stagnation", ga.stagnation_generations,
                 "Stop when the mean fitness has not improved by more than --stagnation-eps (relative) over this "
                 "many generations (0: off)")
      ->capture_default_str();
  app.add_option("--stagnation-eps", ga.stagnation_epsilon, "Relative improvement threshold of --stagnation")
      ->capture_default_str();
  endoproto::cli::CommonFlags common;
  endoproto::cli::add_common_flags(app, common);
  cases_opt->excludes(cl_opt)->excludes(grid_opt)->excludes(tb)->excludes(tp);

  return endoproto::cli::run(app, argc, argv, [&]() -> int {
    // Under mpirun or srun every rank runs this body; rank 0 alone writes (run_control.hpp).
    std::optional<endoproto::MpiRun> mpi;
    if (endoproto::mpi_launched()) control.mpi = &mpi.emplace();
    if (level < 1 || level > 3)
      throw endoproto::cli::UsageError("--level: expected 1, 2 or 3 (got " + std::to_string(level) + ")");
    if (cases_path.empty() && centreline_path.empty())
      throw endoproto::cli::UsageError("--centreline: required (or --cases)");
    if (!mo.duct_motion.empty() && level != 3)
      throw endoproto::cli::UsageError("--duct-motion: level 3 only (the levels below simulate no contact)");
    if (!cases_path.empty() && !population_path.empty())
      throw endoproto::cli::UsageError("--population-out: not with --cases");
    if (level > 1 && pop_opt->count() == 0) ga.population = level == 2 ? 16 : 12;
    if (level > 1 && gen_opt->count() == 0) ga.generations = level == 2 ? 10 : 8;
    if (level == 1 && !grid_path.empty()) throw endoproto::cli::UsageError("--grid: level 1 is geometric and takes no grid");
    if (level == 2 && !grid_path.empty())
      throw endoproto::cli::UsageError("--grid: level 2 simulates without contact and takes no grid");
    if (level == 3 && grid_path.empty() && cases_path.empty())
      throw endoproto::cli::UsageError("--grid: level 3 simulates contact: give the duct's distance grid");
    if (level == 1 && (insertion_speed || step_duration || settle || dt))
      throw endoproto::cli::UsageError("--insertion-speed, --step-duration, --settle, --dt: level 1 is kinematic");
    if (level == 3 && step_duration) throw endoproto::cli::UsageError("--step-duration: level 3 runs no step experiment");
    if (level > 1 && init_path.empty())
      throw endoproto::cli::UsageError(level == 2 ? "--init: level 2 starts from level 1's last generation: give level 1's --population-out (or a design)"
                                                  : "--init: level 3 starts from level 2's last generation: give level 2's --population-out (or a design)");
    if (ga.population < 2)
      throw endoproto::cli::UsageError("--population: must be at least 2 (got " + std::to_string(ga.population) + ")");
    if (ga.generations < 1)
      throw endoproto::cli::UsageError("--generations: must be at least 1 (got " + std::to_string(ga.generations) + ")");
    if (seed < 0) throw endoproto::cli::UsageError("--seed: must be >= 0");
    ga.seed = static_cast<std::uint64_t>(seed);
    try {
      endoproto::validate_ga_settings(ga);
    } catch (const std::invalid_argument& e) {
      throw_as_option_error(e);
    }
    if (insertion_speed && !(std::isfinite(*insertion_speed) && *insertion_speed > 0.0))
      throw endoproto::cli::UsageError("--insertion-speed: must be finite and > 0 mm/s");
    if (dt && !(std::isfinite(*dt) && *dt > 0.0)) throw endoproto::cli::UsageError("--dt: must be finite and > 0 s");
    check_output(out_path, "--out");
    check_output(history_path, "--history");
    check_output(population_path, "--population-out");
    check_output(report_path, "--report");
    check_output(control.checkpoint_path, "--checkpoint");
    control.population_out = !population_path.empty();
    control.base_mb = endoproto::cli::memory_model("endoproto-optimise").base_mb;
    std::vector<std::pair<std::string, std::string>> key = {
        {"centreline", endoproto::file_digest(centreline_path)}, {"frame", frame},
        {"target", target_text}, {"target_branch", target_branch ? std::to_string(*target_branch) : "-"},
        {"target_tolerance", std::to_string(target.max_point_offset_mm)}, {"init", endoproto::file_digest(init_path)}};
    if (!cases_path.empty()) {
      CohortRun cohort{cases_path, aggregate == "worst" ? endoproto::CohortAggregate::Worst : endoproto::CohortAggregate::Mean,
                       init_path, out_path, history_path, report_path};
      if (level > 1) return run_cohort_mechanical(level, cohort, ga, mo, control, mpi ? &*mpi : nullptr, common);
      return run_cohort_level1(cohort, ga, l1, control, mpi ? &*mpi : nullptr, common);
    }
    if (target_branch) target.branch = *target_branch;
    if (!target_text.empty()) target.point_mm = endoproto::cli::parse_point("--target", target_text);

    endoproto::CentrelineReadOptions ro;
    ro.file_frame = *endoproto::parse_frame(frame);
    const endoproto::Centreline centreline = endoproto::read_centreline(centreline_path, ro);
    endoproto::Trajectory trajectory = endoproto::make_trajectory(centreline, target, centreline_path);

    endoproto::OptimiseInit init;
    if (!init_path.empty()) {
      init = endoproto::read_optimise_init(init_path);
    } else if (level == 1) {
      init.base_design = endoproto::default_base_design();
    }
    endoproto::cli::StepProgress bar("optimise", common);
    const auto progress = [&](const endoproto::GenerationRecord& r) {
      char detail[96];
      std::snprintf(detail, sizeof detail, "generation %d/%d  best %.4g  mean %.4g  %.2f s", r.generation,
                    ga.generations, r.best, r.mean, r.wall_time_s);
      bar("generation", double(r.generation) / double(ga.generations), detail);
    };

    if (level == 1) {
      l1.follow.joint_limit_deg = init.base_design.joints.limit_deg;
      std::optional<endoproto::Level1Objective> built;
      try {
        built.emplace(std::move(trajectory), l1);
      } catch (const std::invalid_argument& e) {
        throw_as_option_error(e);
      }
      endoproto::Level1Objective& objective = *built;
      endoproto::check_memory(objective.layout(), static_cast<int>(objective.figure_names().size()), ga, control);
      const std::vector<endoproto::Genome> initial = endoproto::initial_genomes(init, objective, ga.population);
      char l1_text[160];
      std::snprintf(l1_text, sizeof l1_text, "max_links=%d k=%.17g n_max=%.17g steps=%d samples=%d", l1.max_links, l1.k,
                    l1.n_max, l1.follow.progression_steps, l1.follow.samples_per_step);
      key.push_back({"level1", l1_text});
      control.key = endoproto::run_key(1, ga, key);
      bar("generation", 0.0);  // elapsed_s then counts from the run's start, as wall_time_s does
      int worker_exit = 0;
      const std::optional<endoproto::GaResult> run =
          endoproto::run_controlled(objective, ga, initial, progress, control, &worker_exit);
      if (!run) return worker_exit;
      const endoproto::GaResult& result = *run;

      const endoproto::Level1Figures best = objective.figures(result.best.genome, result.best.evaluation);
      endoproto::write_chain_design(out_path, endoproto::level1_best_design(init.base_design, best, ga.seed));
      if (!history_path.empty())
        endoproto::write_file_atomic(history_path, endoproto::history_csv_text(result.history));
      if (!population_path.empty())
        endoproto::write_population(population_path, objective, result.population, init.base_design,
                                    static_cast<int>(result.history.size()) - 1, ga.seed);
      if (!report_path.empty()) {
        endoproto::Level1RunInfo info;
        info.objective = &objective;
        info.settings = &ga;
        info.result = &result;
        info.threads = result.threads;
        info.ranks = endoproto::run_ranks(control);
        info.centreline = centreline_path;
        info.init = init_path;
        endoproto::write_file_atomic(report_path, endoproto::level1_report_json_text(info));
      }
      if (mpi) mpi->finish(0);
      std::printf(
          "best: %d links, %.0f mm, f = %.6g, reached %d/%d, max distance %.3f mm; %ld evaluations in %.3f s\n",
          best.n_links, best.total_length_mm, best.f, best.reached_index, best.target_index, best.max_distance_mm,
          result.evaluations, result.wall_time_s);
      return 0;
    }

    // Levels 2 and 3: everything is checked before the grid is read and the first simulation runs.
    if (insertion_speed) init.base_design.base.insertion_speed_mm_per_s = *insertion_speed;
    endoproto::check_memory(endoproto::mechanical_layout(1),
                            static_cast<int>(endoproto::MechanicalFigures::names().size()), ga, control);
    const endoproto::MechanicalStart start =
        endoproto::mechanical_start(init, level, trajectory, ga.population, ga.seed);
    const endoproto::MechanicalSettings ms = mechanical_settings(level, mo);
    std::optional<endoproto::DistanceGrid> grid;
    if (level == 3) grid = endoproto::read_distance_grid(grid_path);
    endoproto::MechanicalTask task(std::move(trajectory), grid ? &*grid : nullptr, grid_path);
    const double duration_s = task.target_arc_mm() / start.base.base.insertion_speed_mm_per_s + ms.duct.settle_s;
    std::string motion_key = "-";
    if (!mo.duct_motion.empty()) {
      endoproto::DuctMotion motion = endoproto::read_duct_motion(mo.duct_motion);
      motion_key = motion_digest(mo.duct_motion, &motion);
      task.set_motion(std::move(motion), centreline, 0.5 * start.base.links.diameter_mm, duration_s);
    }
    // The estimate counts what the run holds: the grid, the motion's, and the runs under way.
    if (grid) control.base_mb += grid_mb(*grid, task.motion()) + (task.motion() ? motion_mb(*task.motion()) : 0.0);
    control.base_mb += mechanical_runs_mb(start.base, duration_s, ms.duct.sample_period_s, ga.threads);
    std::optional<endoproto::MechanicalObjective> built;
    try {
      built.emplace(start.base, start.table, task, ms);
    } catch (const std::invalid_argument& e) {
      throw_as_option_error(e);
    }
    endoproto::MechanicalObjective& objective = *built;

    key.push_back({"grid", endoproto::file_digest(grid_path)});
    for (const auto& entry : mechanical_key(mo, motion_key)) key.push_back(entry);
    control.key = endoproto::run_key(level, ga, key);
    bar("generation", 0.0);  // elapsed_s then counts from the run's start, as wall_time_s does
    int worker_exit = 0;
    const std::optional<endoproto::GaResult> run =
        endoproto::run_controlled(objective, ga, start.initial, progress, control, &worker_exit);
    if (!run) return worker_exit;
    const endoproto::GaResult& result = *run;
    const endoproto::MechanicalFigures reference = objective.evaluate_design(objective.decode(start.reference));
    const endoproto::MechanicalFigures best = endoproto::MechanicalFigures::unpack(result.best.evaluation.figures);

    endoproto::write_chain_design(out_path, endoproto::mechanical_best_design(objective, result.best.genome, best, ga.seed));
    if (!history_path.empty()) endoproto::write_file_atomic(history_path, endoproto::history_csv_text(result.history));
    if (!population_path.empty())
      endoproto::write_file_atomic(population_path,
                                   endoproto::mechanical_population_json_text(
                                       objective, result.population, static_cast<int>(result.history.size()) - 1,
                                       ga.seed));
    if (!report_path.empty()) {
      endoproto::MechanicalRunInfo info;
      info.objective = &objective;
      info.settings = &ga;
      info.result = &result;
      info.threads = result.threads;
      info.ranks = endoproto::run_ranks(control);
      info.centreline = centreline_path;
      info.grid = grid_path;
      info.duct_motion = mo.duct_motion;
      info.init = init_path;
      info.reference = reference;
      info.reference_genome = start.reference;
      endoproto::write_file_atomic(report_path, endoproto::mechanical_report_json_text(info));
    }
    const double f_best = endoproto::MechanicalObjective::fitness_from_cost(best.cost);
    const double f_ref = endoproto::MechanicalObjective::fitness_from_cost(reference.cost);
    std::printf(
        "best: %d links, cost %.4g (f = %.4g), reference (level-1 lengths, base actuators) cost %.4g (f = %.4g): cost "
        "%.1f %% lower, f x %.3g; reached %d/%d, max distance %.3f mm; %ld evaluations in %.1f s (CPU %.1f s)\n",
        static_cast<int>(best.n_links), best.cost, f_best, reference.cost, f_ref,
        reference.cost > 0.0 ? 100.0 * (1.0 - best.cost / reference.cost) : 0.0, f_best / f_ref,
        std::isfinite(best.reached_index) ? static_cast<int>(best.reached_index) : -1,
        static_cast<int>(best.target_index), best.max_distance_mm, result.evaluations, result.wall_time_s,
        result.cpu_time_s);
    if (mpi) mpi->finish(0);
    return 0;
  });
}
