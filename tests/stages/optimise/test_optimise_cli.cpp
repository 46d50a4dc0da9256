// endoproto-optimise run as a user runs it: its best design reads back as a ChainDesign with the
// reported lengths, its history and report carry what scripts rely on, a saved population
// restarts a run where it stopped, and bad input is a one-line error (exit 1; usage errors exit
// 2) before any evaluation, leaving no output. Levels 2 and 3: test_mechanical_cli.cpp.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "formats/chain_design.hpp"
#include "stages/optimise/population_file.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::line_count;
using endoproto::testing::read_all;
using endoproto::testing::RunResult;

namespace {

const endoproto::testing::ScratchFolder kScratch("optimise-cli");

fs::path work_dir() { return kScratch.root(); }

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

RunResult run(const std::string& args) { return endoproto::testing::run_built_program("endoproto-optimise", args); }


std::string aorta() { return "--centreline '" + endoproto::testing::shared_data("aorta-centerline.vtp") + "' --frame ras"; }

// Output flags into the scratch folder under a prefix.
std::string outputs(const std::string& prefix) {
  const fs::path d = work_dir();
  return " --out '" + (d / (prefix + "-best.json")).string() + "' --history '" + (d / (prefix + "-history.csv")).string() +
         "' --report '" + (d / (prefix + "-report.json")).string() + "' --population-out '" +
         (d / (prefix + "-population.json")).string() + "'";
}

bool any_output(const std::string& prefix) {
  const fs::path d = work_dir();
  for (const char* suffix : {"-best.json", "-history.csv", "-report.json", "-population.json"})
    if (fs::exists(d / (prefix + suffix))) return true;
  return false;
}

}  // namespace

TEST(OptimiseCli, WritesABestDesignWithTheReportedLengthsAndItsRecords) {
  const fs::path d = work_dir();
  const RunResult r = run("--level 1 " + aorta() + " --target-branch 0 --population 20 --generations 10 --seed 3 --threads 2" +
                       outputs("ok"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(read_all(d / "ok-report.json"));
  for (const char* key : {"level", "population", "generations", "evaluations", "seed", "threads", "wall_time_s",
                          "evaluations_per_s", "best"})
    EXPECT_TRUE(report.contains(key)) << key;
  for (const char* key : {"f", "n_links", "link_lengths_mm", "total_length_mm", "reached_index", "target_index",
                          "max_distance_mm", "mean_distance_mm"})
    EXPECT_TRUE(report["best"].contains(key)) << key;
  EXPECT_EQ(report["level"], 1);
  EXPECT_EQ(report["population"], 20);
  EXPECT_EQ(report["generations"], 10);
  EXPECT_EQ(report["evaluations"], 20 + 10 * (20 - 2));  // the two elites are not evaluated again
  EXPECT_EQ(report["seed"], 3);
  EXPECT_EQ(report["threads"], 2);
  EXPECT_EQ(report["best"]["target_index"], 210);  // the left iliac end, the branch's last point

  // Truth: the written design is the default base design with the reported lengths.
  const ChainDesign best = read_chain_design(d / "ok-best.json");
  const std::vector<double> lengths = report["best"]["link_lengths_mm"].get<std::vector<double>>();
  EXPECT_EQ(best.links.lengths_mm, lengths);
  EXPECT_EQ(int(lengths.size()), report["best"]["n_links"].get<int>());
  ChainDesign expected = default_base_design();
  expected.links.lengths_mm = lengths;
  expected.name = best.name;
  expected.description = best.description;
  EXPECT_EQ(best, expected);
  double total = 0.0;
  for (double l : lengths) total += l;
  EXPECT_NEAR(report["best"]["total_length_mm"].get<double>(), total, 1e-9);

  // History: a header and one row per generation, the last best equal to the report's f.
  const std::string history = read_all(d / "ok-history.csv");
  EXPECT_EQ(history.rfind("generation,best,mean,worst,diversity,evaluations,wall_time_s\n", 0), 0u);
  EXPECT_EQ(line_count(history), 12);
  const std::string last = history.substr(history.rfind('\n', history.size() - 2) + 1);
  EXPECT_EQ(std::stod(last.substr(last.find(',') + 1)), report["best"]["f"].get<double>());
  // stdout: one summary line; stderr is not a terminal here, so no progress bar.
  EXPECT_EQ(line_count(r.out), 1);
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(OptimiseCli, ASavedPopulationRestartsTheRunWhereItStopped) {
  const fs::path d = work_dir();
  ASSERT_EQ(run("--level 1 " + aorta() + " --population 16 --generations 8 --seed 5" + outputs("first")).exit_code, 0);
  const auto first = nlohmann::json::parse(read_all(d / "first-report.json"));
  const RunResult r = run("--level 1 " + aorta() + " --population 16 --generations 4 --seed 6 --init '" +
                       (d / "first-population.json").string() + "'" + outputs("second"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Truth: the objective is deterministic, so the restored population's best scores what it
  // scored; with elitism the second run can only keep or improve it.
  const std::string history = read_all(d / "second-history.csv");
  const std::string row0 = history.substr(history.find('\n') + 1);
  EXPECT_EQ(std::stod(row0.substr(row0.find(',') + 1)), first["best"]["f"].get<double>());
  const auto second = nlohmann::json::parse(read_all(d / "second-report.json"));
  EXPECT_GE(second["best"]["f"].get<double>(), first["best"]["f"].get<double>());
}

TEST(OptimiseCli, ADesignInitSeedsThePopulationAndIsTheBase) {
  const fs::path d = work_dir();
  const std::string design = std::string(ENDOPROTO_SOURCE_DIR) + "/samples/designs/default.json";
  ChainDesign base = read_chain_design(design);
  // The documented default base design is the sample's design (its free-text description aside).
  ChainDesign sample = base;
  sample.description = default_base_design().description;
  EXPECT_EQ(sample, default_base_design()) << "samples/designs/default.json and default_base_design() differ";
  base.joints.limit_deg = 40.0;
  base.name = "wide-joints";
  write_chain_design(d / "wide.json", base);
  const RunResult r = run("--level 1 " + aorta() + " --population 10 --generations 2 --init '" + (d / "wide.json").string() +
                       "'" + outputs("init"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ChainDesign best = read_chain_design(d / "init-best.json");
  EXPECT_EQ(best.joints.limit_deg, 40.0);
  const auto report = nlohmann::json::parse(read_all(d / "init-report.json"));
  EXPECT_EQ(report["objective"]["joint_limit_deg"], 40.0);
}

TEST(OptimiseCli, BadInputIsOneLineExitOneAndLeavesNoOutput) {
  const fs::path d = work_dir();
  write_text(d / "empty.csv", "# endoproto centreline, frame: LPS, units: mm\nbranch,index,x_mm,y_mm,z_mm,radius_mm\n");
  write_text(d / "one.csv",
             "# endoproto centreline, frame: LPS, units: mm\nbranch,index,x_mm,y_mm,z_mm,radius_mm\n0,0,1,2,3,4\n");
  ChainDesign off_grid = default_base_design();
  off_grid.links.lengths_mm = {6, 5, 6};
  write_chain_design(d / "off-grid.json", off_grid);
  ASSERT_EQ(run("--level 1 " + aorta() + " --population 4 --generations 1 --max-links 20 --out '" +
                (d / "p20-best.json").string() + "' --population-out '" + (d / "p20.json").string() + "'")
                .exit_code,
            0);
  const std::string p20 = (d / "p20.json").string();

  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {"--centreline '" + (d / "empty.csv").string() + "'", "empty.csv"},
      {"--centreline '" + (d / "one.csv").string() + "'", "one.csv"},
      {aorta() + " --target 0,0,0", "aorta-centerline.vtp: target: point (0, 0, 0) is"},
      {aorta() + " --target-branch 5", "aorta-centerline.vtp: target_branch: must lie in [0, 1]"},
      {aorta() + " --init '" + (d / "off-grid.json").string() + "'", "off-grid.json: links.lengths_mm[1]: 5 mm"},
      {aorta() + " --init '" + p20 + "'", "p20.json: layout.max_links: is 20, the run expects 40"},
      {aorta() + " --init '" + (d / "missing.json").string() + "'", "missing.json"},
  };
  for (const Case& c : cases) {
    const RunResult r = run("--level 1 " + c.args + outputs("bad"));
    EXPECT_EQ(r.exit_code, 1) << c.args << "\n" << r.err;
    EXPECT_EQ(line_count(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(any_output("bad")) << c.args;
  }
}

TEST(OptimiseCli, ThreadsZeroCountsTheCpusTheProcessMayRunOn) {
  // Under taskset -c 0 the process may run on one CPU: --threads 0 must use one thread, not the
  // machine's cores (the report's threads).
  const RunResult r = endoproto::testing::run_shell(
      "taskset -c 0 '" + endoproto::testing::program_path("endoproto-optimise").string() + "' --level 1 " + aorta() +
      " --generations 1 --threads 0" + outputs("taskset"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(read_all(work_dir() / "taskset-report.json"));
  EXPECT_EQ(report["threads"].get<int>(), 1);
}

TEST(OptimiseCli, UsageErrorsExitTwoWithOneLine) {
  // The shared command-line contract (stages/common/cli_main.hpp): flags that do not parse, illegal
  // values and combinations, found while parsing or after, are usage errors.
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {aorta() + " --target-branch 0 --target 1,2,3", "--target"},
      {aorta() + " --no-such-flag", "--no-such-flag"},
      {aorta() + " --population many", "--population"},
      {aorta() + " --population 0", "--population: must be at least 2 (got 0)"},
      {aorta() + " --generations 0", "--generations: must be at least 1 (got 0)"},
      {aorta() + " --elite 40", "--elite: must lie in [0, population) (got 40)"},
      {aorta() + " --k 0", "--k: must be finite and > 0"},
      {aorta() + " --target 1,2", "--target"},
      {aorta() + " --grid g.nrrd", "--grid: level 1 is geometric and takes no grid"},
      {aorta() + " --dt 1e-4", "level 1 is kinematic"},
  };
  for (const Case& c : cases) {
    const RunResult r = run("--level 1 " + c.args + outputs("usage"));
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(line_count(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(any_output("usage")) << c.args;
  }
  const RunResult v = run("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_EQ(v.out.rfind("endoproto-optimise ", 0), 0u) << v.out;
}
