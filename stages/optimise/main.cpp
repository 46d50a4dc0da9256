// endoproto-optimise --level 1 --centreline CL --out BEST.json: the paper's genetic optimisation
// of an endoscope for one inspection task. Level 1 (geometric) is implemented; levels 2 and 3
// (mechanical, through the simulator) are refused with exit code 2.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <unistd.h>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/population_file.hpp"
#include "stages/optimise/run_report.hpp"
#include "stages/optimise/trajectory.hpp"

namespace {

namespace fs = std::filesystem;

// "X,Y,Z" in mm; throws std::invalid_argument naming the option.
Eigen::Vector3d parse_point(const std::string& text, const std::string& option) {
  Eigen::Vector3d p;
  std::stringstream ss(text);
  std::string item;
  int n = 0;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (n >= 3 || used == 0 || used != item.size() || !std::isfinite(v))
      throw std::invalid_argument(option + ": expected X,Y,Z in mm, got '" + text + "'");
    p[n++] = v;
  }
  if (n != 3) throw std::invalid_argument(option + ": expected X,Y,Z in mm, got '" + text + "'");
  return p;
}

// An output's folder must exist before the run starts: a run is not wasted on a typo.
void check_output(const std::string& path, const std::string& option) {
  if (path.empty()) return;
  const fs::path parent = fs::absolute(path).parent_path();
  if (!fs::is_directory(parent))
    throw std::invalid_argument(option + ": folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(path)) throw std::invalid_argument(option + ": '" + path + "' is a folder");
}

// Library settings errors name the setting ("elite_count: ..."); on the command line the user
// knows it by its option.
std::invalid_argument as_option_error(const std::invalid_argument& e) {
  static const std::pair<const char*, const char*> kOptions[] = {
      {"population", "--population"},       {"generations", "--generations"},
      {"tournament_size", "--tournament"},  {"crossover_rate", "--crossover-rate"},
      {"mutation.bit_flip", "--bit-flip"},  {"mutation.integer_change", "--count-mutation"},
      {"elite_count", "--elite"},           {"stagnation_generations", "--stagnation"},
      {"stagnation_epsilon", "--stagnation-eps"}, {"max_links", "--max-links"},
      {"k", "--k"},                         {"n_max", "--n-max"},
      {"progression_steps", "--progression-steps"}, {"samples_per_step", "--samples-per-step"},
      {"joint_limit_deg", "--init: joints.limit_deg"}};
  const std::string what = e.what();
  const std::string field = what.substr(0, what.find(':'));
  for (const auto& [name, option] : kOptions)
    if (field == name) return std::invalid_argument(option + what.substr(field.size()));
  return e;
}

class ProgressBar {
 public:
  explicit ProgressBar(int generations) : total_(generations), on_(::isatty(STDERR_FILENO) == 1) {}
  ~ProgressBar() {
    if (on_ && shown_) std::fputc('\n', stderr);
  }
  void show(const endoproto::GenerationRecord& r) {
    if (!on_) return;
    constexpr int kWidth = 30;
    const int filled = total_ > 0 ? kWidth * r.generation / total_ : kWidth;
    std::fprintf(stderr, "\r[%-*s] generation %d/%d  best %.4g  mean %.4g  %.2f s", kWidth,
                 std::string(static_cast<std::size_t>(filled), '#').c_str(), r.generation, total_, r.best, r.mean,
                 r.wall_time_s);
    std::fflush(stderr);
    shown_ = true;
  }

 private:
  int total_;
  bool on_;
  bool shown_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Genetic optimisation of an articulated endoscope for an inspection task (Dumont, Kuhl, Bidaud, ISR 2002). "
      "Level 1 (geometric): link lengths 4-18 mm by 2 mm and the link count, scored by "
      "f = good * i * exp(-k dist) as the chain is pushed kinematically along the centreline from its source to "
      "the target. Points on the command line are LPS mm.",
      "endoproto-optimise"};
  int level = 1;
  std::string centreline_path, frame = "lps", target_text, init_path, grid_path;
  std::string out_path, history_path, population_path, report_path;
  std::optional<int> target_branch;
  endoproto::TrajectoryTarget target;
  endoproto::GaSettings ga;
  endoproto::Level1Settings l1;
  long long seed = 1;
  app.add_option("--level", level, "Optimisation level: 1 geometric; 2, 3 mechanical (not implemented yet)")
      ->required();
  app.add_option("--centreline", centreline_path, "Centreline (.vtp .csv .json)")->required();
  app.add_option("--frame", frame, "Frame of a .vtp centreline without a SPACE tag (VMTK files: ras)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  auto* tb = app.add_option("--target-branch", target_branch,
                            "Target: the end of this branch (index); default: the end farthest from the source");
  auto* tp = app.add_option("--target", target_text, "Target: the centreline point nearest X,Y,Z (LPS mm)");
  tb->excludes(tp);
  app.add_option("--target-tolerance", target.max_point_offset_mm,
                 "A --target farther than this from the centreline is refused (mm)")
      ->capture_default_str();
  app.add_option("--grid", grid_path, "Distance grid of the duct (levels 2 and 3)");
  app.add_option("--init", init_path,
                 "Base design (ChainDesign JSON: its lengths seed the population, its other fields are kept) or a "
                 "population written by --population-out; default: the documented default design");
  app.add_option("--population", ga.population, "Individuals per generation")->capture_default_str();
  app.add_option("--generations", ga.generations, "Generations after the initial population")->capture_default_str();
  app.add_option("--seed", seed, "Random seed (results are identical for any --threads)")->capture_default_str();
  app.add_option("--threads", ga.threads, "Evaluation threads (0: all cores)")->capture_default_str();
  app.add_option("--out", out_path, "Best design (ChainDesign JSON, for endoproto-simulate)")->required();
  app.add_option("--history", history_path, "Per-generation history (CSV)");
  app.add_option("--population-out", population_path, "Last population (JSON), to continue or to start level 2");
  app.add_option("--report", report_path, "Report (JSON)");
  app.add_option("--max-links", l1.max_links, "Largest link count the genome expresses")->capture_default_str();
  app.add_option("--k", l1.k, "k of f = good * i * exp(-k dist) and of good")->capture_default_str();
  app.add_option("--n-max", l1.n_max, "Link count at which good = 2")->capture_default_str();
  app.add_option("--progression-steps", l1.follow.progression_steps,
                 "Steps of the sum dist from the source to the target (each 1/N of the target's arc)")
      ->capture_default_str();
  app.add_option("--samples-per-step", l1.follow.samples_per_step, "Chain placements per progression step")
      ->capture_default_str();
  app.add_option("--tournament", ga.tournament_size, "Tournament size of the selection")->capture_default_str();
  app.add_option("--crossover-rate", ga.crossover_rate, "Probability that a child is a crossover")
      ->capture_default_str();
  app.add_option("--bit-flip", ga.mutation.bit_flip, "Mutation: probability of each bit flip")->capture_default_str();
  app.add_option("--count-mutation", ga.mutation.integer_change, "Mutation: probability that the link count moves")
      ->capture_default_str();
  app.add_option("--elite", ga.elite_count, "Best individuals kept unchanged each generation")->capture_default_str();
  app.add_option("--stagnation", ga.stagnation_generations,
                 "Stop when the mean fitness has not improved by more than --stagnation-eps (relative) over this "
                 "many generations (0: off)")
      ->capture_default_str();
  app.add_option("--stagnation-eps", ga.stagnation_epsilon, "Relative improvement threshold of --stagnation")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "endoproto-optimise: " << e.what() << "\n";
    return 1;
  }

  if (level == 2 || level == 3) {
    std::cerr << "endoproto-optimise: --level " << level
              << ": not implemented yet (levels 2 and 3 need the simulate library)\n";
    return 2;
  }
  try {
    if (level != 1) throw std::invalid_argument("--level: expected 1, 2 or 3 (got " + std::to_string(level) + ")");
    if (!grid_path.empty()) throw std::invalid_argument("--grid: level 1 is geometric and takes no grid");
    if (ga.population < 2) throw std::invalid_argument("--population: must be at least 2 (got " + std::to_string(ga.population) + ")");
    if (ga.generations < 1)
      throw std::invalid_argument("--generations: must be at least 1 (got " + std::to_string(ga.generations) + ")");
    if (seed < 0) throw std::invalid_argument("--seed: must be >= 0");
    ga.seed = static_cast<std::uint64_t>(seed);
    try {
      endoproto::validate_ga_settings(ga);
    } catch (const std::invalid_argument& e) {
      throw as_option_error(e);
    }
    check_output(out_path, "--out");
    check_output(history_path, "--history");
    check_output(population_path, "--population-out");
    check_output(report_path, "--report");
    if (target_branch) target.branch = *target_branch;
    if (!target_text.empty()) target.point_mm = parse_point(target_text, "--target");

    endoproto::CentrelineReadOptions ro;
    ro.file_frame = *endoproto::parse_frame(frame);
    const endoproto::Centreline centreline = endoproto::read_centreline(centreline_path, ro);
    endoproto::Trajectory trajectory = endoproto::make_trajectory(centreline, target, centreline_path);

    endoproto::OptimiseInit init;
    if (!init_path.empty()) {
      init = endoproto::read_optimise_init(init_path);
    } else {
      init.base_design = endoproto::default_base_design();
    }
    l1.follow.joint_limit_deg = init.base_design.joints.limit_deg;
    std::optional<endoproto::Level1Objective> built;
    try {
      built.emplace(std::move(trajectory), l1);
    } catch (const std::invalid_argument& e) {
      throw as_option_error(e);
    }
    endoproto::Level1Objective& objective = *built;
    const std::vector<endoproto::Genome> initial = endoproto::initial_genomes(init, objective, ga.population);

    ProgressBar bar(ga.generations);
    const endoproto::GaResult result = endoproto::run_genetic_algorithm(
        objective, ga, initial, [&](const endoproto::GenerationRecord& r) { bar.show(r); });

    const endoproto::Level1Figures best = objective.figures(result.best.genome, result.best.evaluation);
    endoproto::write_chain_design(out_path, endoproto::level1_best_design(init.base_design, best, ga.seed));
    if (!history_path.empty()) endoproto::write_file_atomic(history_path, endoproto::history_csv_text(result.history));
    if (!population_path.empty())
      endoproto::write_population(population_path, objective, result.population, init.base_design,
                                  static_cast<int>(result.history.size()) - 1, ga.seed);
    if (!report_path.empty()) {
      endoproto::Level1RunInfo info;
      info.objective = &objective;
      info.settings = &ga;
      info.result = &result;
      info.threads = result.threads;
      info.centreline = centreline_path;
      info.init = init_path;
      endoproto::write_file_atomic(report_path, endoproto::level1_report_json_text(info));
    }
    std::printf("best: %d links, %.0f mm, f = %.6g, reached %d/%d, max distance %.3f mm; %ld evaluations in %.3f s\n",
                best.n_links, best.total_length_mm, best.f, best.reached_index, best.target_index,
                best.max_distance_mm, result.evaluations, result.wall_time_s);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "endoproto-optimise: " << e.what() << "\n";
    return 1;
  }
}
