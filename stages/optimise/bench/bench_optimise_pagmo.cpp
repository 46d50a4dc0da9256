// bench-optimise-pagmo: the level-1 experiment repeated over seeds, with beside it, on the same
// objective and with the same evaluation budget, pagmo2's simple genetic algorithm (pagmo::sga,
// its default operators: tournament of 2, exponential crossover 0.9, polynomial mutation 0.02,
// pure elitist reinsertion) and random search. Prints, per method, the mean and spread of f,
// of the link count and of the maximum link-to-trajectory distance, the share of runs whose best
// design reaches the target, evaluations and wall time per run.
//
// pagmo sees the genome as 41 integers: the link count in [1, 40] and the 40 length codes in
// [0, 7] (head first, the layout of level1_objective.hpp); a candidate is scored by the same
// Level1Objective. pagmo evolves on one thread (sga has no batch evaluator); ours runs on
// --threads; random search evaluates on --threads too.
#include <CLI/CLI.hpp>
#include <pagmo/algorithms/sga.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numeric>
#include <string>
#include <vector>
#include <time.h>

#include "formats/centreline_io/centreline_io.hpp"
#include "stages/optimise/genetic_algorithm.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/phantom_trajectories.hpp"
#include "stages/optimise/worker_pool.hpp"

namespace {

using namespace endoproto;

// The level-1 objective as a pagmo user-defined problem (minimises -f).
struct Level1Problem {
  const Level1Objective* objective = nullptr;

  std::vector<double> lengths(const pagmo::vector_double& x) const {
    const int n = static_cast<int>(std::lround(x[0]));
    const Level1Settings& s = objective->settings();
    std::vector<double> l(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j)  // x[1] is the head's link
      l[static_cast<std::size_t>(n - 1 - j)] = s.min_length_mm + s.length_step_mm * std::lround(x[1 + j]);
    return l;
  }
  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    const Genome g = objective->encode(lengths(x), "pagmo");
    return {-objective->evaluate(g, EvaluationContext{}).fitness};
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    const int n = objective->settings().max_links;
    pagmo::vector_double lo(static_cast<std::size_t>(n) + 1, 0.0), hi(static_cast<std::size_t>(n) + 1, 7.0);
    lo[0] = 1.0;
    hi[0] = n;
    return {lo, hi};
  }
  pagmo::vector_double::size_type get_nix() const { return static_cast<std::size_t>(objective->settings().max_links) + 1; }
  std::string get_name() const { return "endoproto level 1"; }
};

struct RunFigures {
  double f = 0.0, n_links = 0.0, max_distance_mm = 0.0, mean_distance_mm = 0.0, total_length_mm = 0.0;
  bool reached = false;
  long evaluations = 0;
  double wall_s = 0.0, cpu_s = 0.0;
};

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

RunFigures figures_of(const Level1Objective& o, const Genome& g) {
  const Evaluation e = o.evaluate(g, EvaluationContext{});
  const Level1Figures f = o.figures(g, e);
  RunFigures r;
  r.f = f.f;
  r.n_links = f.n_links;
  r.max_distance_mm = f.max_distance_mm;
  r.mean_distance_mm = f.mean_distance_mm;
  r.total_length_mm = f.total_length_mm;
  r.reached = f.reached_index >= f.target_index;
  return r;
}

struct Summary {
  double mean = 0, sd = 0, median = 0, min = 0, max = 0;
};

Summary summarise(std::vector<double> v) {
  Summary s;
  const double n = double(v.size());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / n;
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / (n - 1.0)) : 0.0;
  std::sort(v.begin(), v.end());
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  s.min = v.front();
  s.max = v.back();
  return s;
}

void print_method(const char* name, const std::vector<RunFigures>& runs) {
  std::vector<double> f, n, mx, mean, evals, wall, cpu;
  int reached = 0;
  for (const RunFigures& r : runs) {
    f.push_back(r.f);
    n.push_back(r.n_links);
    mx.push_back(r.max_distance_mm);
    mean.push_back(r.mean_distance_mm);
    evals.push_back(double(r.evaluations));
    wall.push_back(r.wall_s);
    cpu.push_back(r.cpu_s);
    reached += r.reached;
  }
  const Summary sf = summarise(f), sn = summarise(n), sm = summarise(mx), sa = summarise(mean), se = summarise(evals),
                sw = summarise(wall), sc = summarise(cpu);
  std::printf("%-8s f %7.2f +- %5.2f (median %7.2f, %7.2f..%7.2f)  links %5.1f +- %4.1f  max dist %4.2f +- %4.2f mm"
              "  mean dist %4.2f mm  reached %2d/%zu  evals %6.0f  %.3f s/run (CPU %.3f s)\n",
              name, sf.mean, sf.sd, sf.median, sf.min, sf.max, sn.mean, sn.sd, sm.mean, sm.sd, sa.mean, reached,
              runs.size(), se.mean, sw.mean, sc.mean);
}

double median_f(const std::vector<RunFigures>& runs) {
  std::vector<double> f;
  for (const RunFigures& r : runs) f.push_back(r.f);
  return summarise(f).median;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Level-1 experiment over seeds: ours vs pagmo::sga vs random search, same objective and budget",
               "bench-optimise-pagmo"};
  std::string centreline_path, frame = "lps", phantom;
  int target_branch = -1, seeds = 30, threads = 2;
  GaSettings ga;
  auto* cl = app.add_option("--centreline", centreline_path, "Centreline (.vtp .csv .json)");
  app.add_option("--frame", frame, "Frame of a .vtp without a SPACE tag")->capture_default_str();
  app.add_option("--target-branch", target_branch, "Target branch (-1: the farthest end)")->capture_default_str();
  app.add_option("--phantom", phantom, "Instead of a centreline: helix (R 25, pitch 80, 0.75 turn) or s-curve (R 30)")
      ->excludes(cl);
  app.add_option("--seeds", seeds, "Runs per method (seeds 1..N)")->capture_default_str();
  app.add_option("--population", ga.population, "Population")->capture_default_str();
  app.add_option("--generations", ga.generations, "Generations")->capture_default_str();
  app.add_option("--threads", threads, "Threads for ours and random search")->capture_default_str();
  // Our algorithm's settings, to study them against the same baselines.
  app.add_option("--tournament", ga.tournament_size, "Our tournament size")->capture_default_str();
  app.add_option("--elite", ga.elite_count, "Our elite count")->capture_default_str();
  app.add_option("--crossover", ga.crossover_rate, "Our crossover rate")->capture_default_str();
  app.add_option("--bit-flip", ga.mutation.bit_flip, "Our bit-flip rate")->capture_default_str();
  app.add_option("--integer-change", ga.mutation.integer_change, "Our link-count change rate")->capture_default_str();
  bool ours_only = false;
  app.add_flag("--ours-only", ours_only, "Run only ours (no pagmo, no random search)");
  CLI11_PARSE(app, argc, argv);

  try {
    Trajectory trajectory;
    if (phantom == "helix") {
      trajectory = helix_trajectory(25, 80, 0.75, 10);
    } else if (phantom == "s-curve") {
      trajectory = s_curve_trajectory(30, 20);
    } else if (!phantom.empty()) {
      throw std::invalid_argument("--phantom: expected helix or s-curve");
    } else {
      if (centreline_path.empty()) throw std::invalid_argument("--centreline or --phantom is required");
      CentrelineReadOptions ro;
      ro.file_frame = *parse_frame(frame);
      TrajectoryTarget target;
      if (target_branch >= 0) target.branch = target_branch;
      trajectory = make_trajectory(read_centreline(centreline_path, ro), target, centreline_path);
    }
    Level1Objective objective(trajectory, Level1Settings{});
    std::printf("trajectory %s: %d points, target index %d at %.1f mm; population %d, %d generations, %d seeds\n",
                trajectory.where.c_str(), trajectory.size(), trajectory.target_index, trajectory.target_arc_mm(),
                ga.population, ga.generations, seeds);

    using Clock = std::chrono::steady_clock;
    std::vector<RunFigures> ours, theirs, random;
    WorkerPool pool(threads);
    for (int seed = 1; seed <= seeds; ++seed) {
      ga.seed = static_cast<std::uint64_t>(seed);
      ga.threads = threads;
      const GaResult r = run_genetic_algorithm(objective, ga);
      RunFigures a = figures_of(objective, r.best.genome);
      a.evaluations = r.evaluations;
      a.wall_s = r.wall_time_s;
      a.cpu_s = r.cpu_time_s;
      ours.push_back(a);
      if (ours_only) continue;

      // pagmo: its initial population plus `generations` generations of `population` children.
      auto t0 = Clock::now();
      double c0 = process_cpu_seconds();
      pagmo::problem problem{Level1Problem{&objective}};
      pagmo::population pop{problem, static_cast<pagmo::population::size_type>(ga.population),
                            static_cast<unsigned>(seed)};
      pagmo::sga algorithm(static_cast<unsigned>(ga.generations));
      algorithm.set_seed(static_cast<unsigned>(seed));
      pop = algorithm.evolve(pop);
      const Level1Problem* udp = pop.get_problem().extract<Level1Problem>();
      RunFigures b = figures_of(objective, objective.encode(udp->lengths(pop.champion_x()), "pagmo"));
      b.evaluations = static_cast<long>(pop.get_problem().get_fevals());
      b.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      b.cpu_s = process_cpu_seconds() - c0;
      theirs.push_back(b);

      // Random search: as many random genomes as our run evaluated.
      t0 = Clock::now();
      c0 = process_cpu_seconds();
      std::vector<double> f(static_cast<std::size_t>(r.evaluations));
      std::vector<Genome> g(f.size());
      pool.parallel_for(f.size(), [&](std::size_t i, int) {
        RandomStream rng(ga.seed, 0, i, StreamPurpose::Baseline);
        g[i] = random_genome(objective.layout(), rng);
        f[i] = objective.evaluate(g[i], EvaluationContext{}).fitness;
      });
      const std::size_t best = static_cast<std::size_t>(std::max_element(f.begin(), f.end()) - f.begin());
      RunFigures c = figures_of(objective, g[best]);
      c.evaluations = r.evaluations;
      c.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      c.cpu_s = process_cpu_seconds() - c0;
      random.push_back(c);
      std::fprintf(stderr, "\rseed %d/%d", seed, seeds);
    }
    std::fprintf(stderr, "\n");
    print_method("ours", ours);
    if (ours_only) return 0;
    print_method("pagmo", theirs);
    print_method("random", random);
    const double mo = median_f(ours), mp = median_f(theirs);
    std::printf("median f: ours %.2f, pagmo %.2f: ours %s pagmo's\n", mo, mp, mo >= mp ? ">=" : "<");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench-optimise-pagmo: " << e.what() << "\n";
    return 1;
  }
}
