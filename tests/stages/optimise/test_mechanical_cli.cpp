// endoproto-optimise --level 2 and 3 run as a user runs them, on a 3D S-curve tube built
// analytically (radius 3 mm around a curve of known geometry): level 1's population starts level
// 2 and level 2's starts level 3 with the lengths kept; the best design replays in
// endoproto-simulate with the very figures the report gives (the independent route: the other
// program on the written files); a seed gives byte-identical outputs on 1 and 2 threads; bad
// input is one line, exit 1, before any evaluation, with no output.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <unistd.h>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/optimise/phantom_trajectories.hpp"
#include "tests/stages/optimise/mechanical_fixtures.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::line_count;
using endoproto::testing::read_all;
using endoproto::testing::RunResult;
using json = nlohmann::json;

namespace {

const endoproto::testing::ScratchFolder kScratch("mechanical-cli");

fs::path work_dir() { return kScratch.root(); }

RunResult run(const std::string& args) { return endoproto::testing::run_built_program("endoproto-optimise", args); }


// Built by appending: GCC 12 warns falsely on "literal" + std::string&&.
std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += "'";
  return s;
}

// The phantom: mechanical_fixtures.hpp's S-curve duct. Written once.
using Phantom = endoproto::testing::SCurveDuct;

const Phantom& phantom() {
  static const Phantom p = endoproto::testing::write_s_curve_duct(work_dir());
  return p;
}

std::string outputs(const std::string& prefix) {
  const fs::path d = work_dir();
  return " --out " + q(d / (prefix + "-best.json")) + " --history " + q(d / (prefix + "-history.csv")) +
         " --report " + q(d / (prefix + "-report.json")) + " --population-out " + q(d / (prefix + "-population.json"));
}

bool any_output(const std::string& prefix) {
  const fs::path d = work_dir();
  for (const char* suffix : {"-best.json", "-history.csv", "-report.json", "-population.json"})
    if (fs::exists(d / (prefix + suffix))) return true;
  return false;
}

// Small budgets at 25 mm/s (2.5 s to the target) and a 1 s step experiment.
const std::string kQuick = " --insertion-speed 25 --population 4 --generations 1 --seed 11";

std::string level1_population() {
  static const std::string path = [] {
    const fs::path d = work_dir();
    const RunResult r = run("--level 1 --centreline " + q(phantom().centreline) +
                         " --population 8 --generations 2 --max-links 14" + outputs("l1"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return (d / "l1-population.json").string();
  }();
  return path;
}

std::string level2_population() {
  static const std::string path = [] {
    const fs::path d = work_dir();
    const RunResult r = run("--level 2 --centreline " + q(phantom().centreline) + " --init " + q(level1_population()) +
                         kQuick + " --step-duration 1" + outputs("l2"));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return (d / "l2-population.json").string();
  }();
  return path;
}

std::vector<double> lengths_of(const json& individual) { return individual["link_lengths_mm"].get<std::vector<double>>(); }

}  // namespace

TEST(MechanicalCli, LevelOneStartsLevelTwoWhichStartsLevelThreeWithTheLengthsKept) {
  const fs::path d = work_dir();
  const json p1 = json::parse(read_all(level1_population()));
  const json p2 = json::parse(read_all(level2_population()));
  const RunResult r3 = run("--level 3 --centreline " + q(phantom().centreline) + " --grid " + q(phantom().grid) +
                        " --init " + q(level2_population()) + kQuick + outputs("l3"));
  ASSERT_EQ(r3.exit_code, 0) << r3.err;
  const json p3 = json::parse(read_all(d / "l3-population.json"));

  // Truth: level 2's lengths table is level 1's last generation's distinct chains, best first;
  // level 3 carries it unchanged, and every candidate's lengths come from it.
  std::vector<std::vector<double>> distinct;
  for (const json& ind : p1["individuals"]) {
    const auto l = lengths_of(ind);
    if (std::find(distinct.begin(), distinct.end(), l) == distinct.end()) distinct.push_back(l);
  }
  EXPECT_EQ(p2["layout"]["lengths_table"].get<std::vector<std::vector<double>>>(), distinct);
  EXPECT_EQ(p3["layout"]["lengths_table"], p2["layout"]["lengths_table"]);
  EXPECT_EQ(p2["level"], 2);
  EXPECT_EQ(p3["level"], 3);
  for (const json* p : {&p2, &p3})
    for (const json& ind : (*p)["individuals"])
      EXPECT_NE(std::find(distinct.begin(), distinct.end(), lengths_of(ind)), distinct.end());

  for (const char* level : {"l2", "l3"}) {
    const json report = json::parse(read_all(d / (std::string(level) + "-report.json")));
    for (const char* key : {"level", "population", "generations", "evaluations", "seed", "threads", "wall_time_s",
                            "evaluations_per_s", "best", "reference", "improvement"})
      EXPECT_TRUE(report.contains(key)) << level << " " << key;
    for (const char* key :
         {"f", "n_links", "link_lengths_mm", "total_length_mm", "reached_index", "target_index", "max_distance_mm",
          "mean_distance_mm", "controller", "links", "dt_s", "integrator", "simulated_time_s", "wall_time_s",
          "real_time_factor", "steps", "reached_depth_mm", "reached_target", "time_to_target_s", "stalled",
          "stall_time_s", "max_contact_force_N", "mean_contact_force_N", "contact_impulse_Ns", "max_penetration_mm",
          "max_centreline_deviation_mm", "sma_energy_J"})
      EXPECT_TRUE(report["best"].contains(key)) << level << " " << key;
    EXPECT_EQ(report["evaluations"], 4 + 1 * (4 - 2));  // the two elites (the default) are not evaluated again
    // The written design is the best candidate: its lengths and parameters are the report's.
    const ChainDesign best = read_chain_design(d / (std::string(level) + "-best.json"));
    EXPECT_EQ(best.links.lengths_mm, report["best"]["link_lengths_mm"].get<std::vector<double>>());
    EXPECT_EQ(best.sma.lever_arm_mm, report["best"]["parameters"]["sma.lever_arm_mm"].get<double>());
    EXPECT_EQ(best.controller.kp_W_per_rad, report["best"]["parameters"]["controller.kp_W_per_rad"].get<double>());
    EXPECT_EQ(best.base.insertion_speed_mm_per_s, 25.0);
    // The reference is in the initial population and elitism keeps the best: never worse.
    EXPECT_LE(report["improvement"]["cost_best"].get<double>(), report["improvement"]["cost_reference"].get<double>());
  }
  // Level 3's initial population is level 2's last generation (best first) and the reference: its
  // first history row's best is at least level 2's best, re-scored with contact.
  EXPECT_EQ(line_count(read_all(d / "l3-history.csv")), 3);
}

TEST(MechanicalCli, TheBestDesignReplaysInEndoprotoSimulateWithTheReportedFigures) {
  const fs::path d = work_dir();
  const RunResult r = run("--level 3 --centreline " + q(phantom().centreline) + " --grid " + q(phantom().grid) +
                       " --init " + q(phantom().design) + kQuick + " --threads 2" + outputs("replay"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json best = json::parse(read_all(d / "replay-report.json"))["best"];
  ASSERT_FALSE(best["diverged"].get<bool>());
  std::ostringstream args;
  args.precision(17);
  args << "--grid " << q(phantom().grid) << " --centreline " << q(phantom().centreline) << " --design "
       << q(d / "replay-best.json") << " --controller follow --integrator " << best["integrator"].get<std::string>() << " --dt "
       << best["dt_s"].get<double>() << " --depth " << best["depth_mm"].get<double>() << " --duration "
       << best["duration_s"].get<double>() << " --out " << q(d / "replay.csv") << " --report "
       << q(d / "replay-sim.json");
  const RunResult s = endoproto::testing::run_built_program("endoproto-simulate", args.str());
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const json sim = json::parse(read_all(d / "replay-sim.json"));
  // Truth: the same model, duct, controller and steps in the other program. Same code path, so
  // equal to the last bit (compared to 1e-12 relative).
  for (const char* key : {"simulated_time_s", "steps", "reached_depth_mm", "max_contact_force_N",
                          "mean_contact_force_N", "contact_impulse_Ns", "max_penetration_mm",
                          "max_centreline_deviation_mm", "sma_energy_J"}) {
    const double a = best[key].get<double>(), b = sim[key].get<double>();
    EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, std::abs(b))) << key;
  }
  EXPECT_EQ(best["reached_target"], sim["reached_target"]);
}

TEST(MechanicalCli, TheStepExperimentOfALevelTwoBestReplaysInEndoprotoSimulate) {
  const fs::path d = work_dir();
  const RunResult r = run("--level 2 --centreline " + q(phantom().centreline) + " --init " + q(phantom().design) +
                       kQuick + " --step-duration 1" + outputs("step"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json best = json::parse(read_all(d / "step-report.json"))["best"];
  const RunResult s = endoproto::testing::run_built_program("endoproto-simulate", "--design " + q(d / "step-best.json") +
                                                         " --step-order 10 --duration 1 --integrator semi-implicit --out " + q(d / "step.csv") +
                                                         " --report " + q(d / "step-sim.json"));
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const json sim = json::parse(read_all(d / "step-sim.json"));
  // Truth: endoproto-simulate's Figure 4 experiment on the written design; the level-2 figures
  // are the maxima over the joints (a joint never settled counts the whole duration).
  double response = 0.0, overshoot = 0.0;
  for (const json& v : sim["response_time_s"]) response = std::max(response, v.is_null() ? 1.0 : v.get<double>());
  for (const json& v : sim["overshoot_deg"]) overshoot = std::max(overshoot, v.get<double>());
  EXPECT_DOUBLE_EQ(best["step_order"]["max_response_time_s"].get<double>(), response);
  EXPECT_DOUBLE_EQ(best["step_order"]["max_overshoot_deg"].get<double>(), overshoot);
  EXPECT_DOUBLE_EQ(best["step_order"]["sma_energy_J"].get<double>(), sim["sma_energy_J"].get<double>());
}

TEST(MechanicalCli, ASeedGivesByteIdenticalOutputsOnOneAndTwoThreads) {
  const fs::path d = work_dir();
  for (int level : {2, 3}) {
    const std::string common = "--level " + std::to_string(level) + " --centreline " + q(phantom().centreline) +
                               (level == 3 ? " --grid " + q(phantom().grid) + " --init " + q(level2_population())
                                           : " --init " + q(level1_population()) + " --step-duration 1") +
                               kQuick;
    const std::string one = "t1-" + std::to_string(level), two = "t2-" + std::to_string(level);
    ASSERT_EQ(run(common + " --threads 1" + outputs(one)).exit_code, 0);
    ASSERT_EQ(run(common + " --threads 2" + outputs(two)).exit_code, 0);
    EXPECT_EQ(read_all(d / (one + "-best.json")), read_all(d / (two + "-best.json"))) << level;
    EXPECT_EQ(read_all(d / (one + "-population.json")), read_all(d / (two + "-population.json"))) << level;
    // The history differs only in its wall-time column.
    const auto without_time = [](const std::string& csv) {
      std::string out;
      std::stringstream s(csv);
      std::string line;
      while (std::getline(s, line)) out += line.substr(0, line.rfind(',')) + "\n";
      return out;
    };
    EXPECT_EQ(without_time(read_all(d / (one + "-history.csv"))), without_time(read_all(d / (two + "-history.csv"))));
  }
}

TEST(MechanicalCli, BadInputIsOneLineExitOneBeforeAnyEvaluationAndLeavesNoOutput) {
  const fs::path d = work_dir();
  const std::string cl = " --centreline " + q(phantom().centreline);
  // A level-2 population whose genes were edited, and one whose genome points past the table.
  json edited = json::parse(read_all(level2_population()));
  edited["layout"]["reals"][0]["max"] = 0.3;
  std::ofstream(d / "edited.json") << edited.dump();
  json past = json::parse(read_all(level2_population()));
  past["individuals"][0]["genome"]["integers"][0] = 9999;
  std::ofstream(d / "past.json") << past.dump();
  ChainDesign wide;
  wide.links.lengths_mm = {8, 8, 8};
  wide.sma.lever_arm_mm = 2.0;
  write_chain_design(d / "wide.json", wide);
  // A grid of a tube elsewhere: the centreline is not in its lumen.
  write_distance_grid(d / "elsewhere.nrrd",
                      endoproto::testing::tube_grid({Eigen::Vector3d(100, 0, 0), Eigen::Vector3d(100, 0, 60)}, 3.0, 1.0));
  std::ofstream(d / "empty.csv") << "# endoproto centreline, frame: LPS, units: mm\nbranch,index,x_mm,y_mm,z_mm,radius_mm\n";

  struct Case {
    std::string args, expected;
    int exit_code = 1;  // 2: a usage error (an illegal value or combination of flags)
  };
  const std::string grid = " --grid " + q(phantom().grid);
  const std::vector<Case> cases = {
      {"--level 2" + cl, "--init: level 2 starts from level 1's last generation", 2},
      {"--level 3" + cl + " --init " + q(level2_population()), "--grid: level 3 simulates contact", 2},
      {"--level 2" + cl + grid + " --init " + q(level1_population()), "--grid: level 2 simulates without contact", 2},
      {"--level 3" + cl + grid + " --init " + q(level2_population()) + " --step-duration 2", "--step-duration: level 3", 2},
      {"--level 3" + cl + grid + " --init " + q(level1_population()), "l1-population.json: level: a level-1 population cannot start level 3"},
      {"--level 1" + cl + " --init " + q(level2_population()), "l2-population.json: level: a level-2 population cannot initialise level 1"},
      {"--level 2" + cl + " --init " + q(d / "edited.json"), "edited.json: layout.reals[0]: is sma.wire_diameter_mm [0.1, 0.3]"},
      {"--level 3" + cl + grid + " --init " + q(d / "past.json"), "past.json: individuals[0]: genome.lengths: must lie in"},
      {"--level 2" + cl + " --init " + q(d / "wide.json"), "wide.json: sma.lever_arm_mm: 2 mm lies outside"},
      {"--level 3" + cl + " --grid " + q(d / "elsewhere.nrrd") + " --init " + q(phantom().design), "elsewhere.nrrd: distance_mm: trajectory point 0"},
      {"--level 2" + cl + " --init " + q(phantom().design) + " --population 0", "--population: must be at least 2 (got 0)", 2},
      {"--level 3" + cl + grid + " --init " + q(phantom().design) + " --generations 0", "--generations: must be at least 1 (got 0)", 2},
      {"--level 2" + cl + " --init " + q(phantom().design) + " --insertion-speed -1", "--insertion-speed: must be finite and > 0", 2},
      {"--level 2 --centreline " + q(d / "empty.csv") + " --init " + q(phantom().design), "empty.csv"},
      {"--level 4" + cl, "--level: expected 1, 2 or 3 (got 4)", 2},
  };
  for (const Case& c : cases) {
    const RunResult r = run(c.args + outputs("bad"));
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args << "\n" << r.err;
    EXPECT_EQ(line_count(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(any_output("bad")) << c.args;
  }
}
